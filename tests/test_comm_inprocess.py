import pytest

from dslam.comm.inprocess import BusConfig, InProcessBus, LinkParams


def _bus(**link):
    bus = InProcessBus(BusConfig(default=LinkParams(**link)))
    inbox = {"a": [], "b": [], "c": []}
    for name in inbox:
        bus.subscribe(name, "t", lambda s, p, t, name=name: inbox[name].append((s, p, t)))
    return bus, inbox


def test_delivery_after_latency_to_every_other_robot():
    bus, inbox = _bus(latency_s=0.5)
    bus.publish("a", "t", b"hello", 1.0)
    bus.step(1.4)
    assert inbox["b"] == [] and inbox["a"] == []
    bus.step(1.5)
    assert inbox["b"] == [("a", b"hello", 1.5)] and inbox["c"] == [("a", b"hello", 1.5)] and inbox["a"] == []
    assert bus.stats.by_robot()["b"]["received_bytes"] == 5


def test_bandwidth_queues_messages():
    bus, inbox = _bus(bandwidth_bps=8000.0)
    bus.publish("a", "t", b"x" * 1000, 0.0)
    bus.publish("a", "t", b"y" * 1000, 0.0)
    bus.step(10.0)
    assert [t for _, _, t in inbox["b"]] == pytest.approx([1.0, 2.0])


def test_outage_and_loss_are_counted():
    bus = InProcessBus(BusConfig(links={"a->b": LinkParams(outages=[(5.0, 10.0)])},
                                 default=LinkParams(drop_probability=0.3), seed=1))
    got = []
    bus.subscribe("b", "t", lambda s, p, t: got.append(t))
    bus.subscribe("c", "t", lambda s, p, t: None)
    for k in range(20):
        bus.publish("a", "t", b"m", float(k))
    bus.flush()
    assert got == [float(k) for k in range(20) if not 5 <= k < 10]
    status = bus.stats.by_status()
    assert status["outage"] == 5 and status["delivered"] == 15 + (20 - status["lost"])
    assert 2 <= status["lost"] <= 12  # a -> c loses about 30 percent


def test_same_seed_same_losses_and_bytes_only():
    def run():
        bus, inbox = _bus(drop_probability=0.5)
        for k in range(50):
            bus.publish("a", "t", bytes([k]), float(k))
        bus.flush()
        return [p for _, p, _ in inbox["b"]]
    assert run() == run()
    bus, _ = _bus()
    with pytest.raises(TypeError, match="bytes only"):
        bus.publish("a", "t", {"not": "bytes"}, 0.0)
    with pytest.raises(ValueError):
        LinkParams(outages=[(3.0, 2.0)])


def test_a_queued_outage_delivers_late_in_order():
    from dslam.comm.inprocess import OutageMode

    bus = InProcessBus(BusConfig(default=LinkParams(outages=[(5.0, 10.0)], outage_mode=OutageMode.QUEUE)))
    got = []
    bus.subscribe("b", "t", lambda s, p, t: got.append((p, t)))
    for k in range(15):
        bus.publish("a", "t", bytes([k]), float(k))
        bus.step(float(k))
    assert [p[0] for p, _ in got] == list(range(15))  # nothing lost, in order
    assert [t for p, t in got if 5 <= p[0] <= 9] == [10.0] * 5  # held until the link was back
    assert [t for p, t in got if p[0] < 5] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert bus.stats.by_status() == {"delivered": 15}
