import time

import pytest

zenoh = pytest.importorskip("zenoh")

from dslam.comm.zenoh_bus import ZenohBus, ZenohParams  # noqa: E402

KEY = b"team-key-for-tests-0123456789"


def _pair(port, **link):
    a = ZenohBus("a", ZenohParams(team="t", listen=[f"tcp/127.0.0.1:{port}"], link=link), KEY)
    b = ZenohBus("b", ZenohParams(team="t", listen=[f"tcp/127.0.0.1:{port + 1}"],
                                  connect=[f"tcp/127.0.0.1:{port}"]), KEY)
    time.sleep(0.5)
    return a, b


def _wait(cond, bus_list, seconds=5.0):
    end = time.monotonic() + seconds
    while time.monotonic() < end and not cond():
        for bus in bus_list:
            bus.step(0.0)
        time.sleep(0.02)


def test_two_robots_exchange_bytes_over_zenoh_and_recover_losses():
    a, b = _pair(27447, drop_probability=0.3)
    a.p.reliable.nack_interval_s = b.p.reliable.nack_interval_s = 0.1
    a.p.reliable.heartbeat_interval_s = 0.1
    got = []
    b.subscribe("b", "submap", lambda s, p, t: got.append((s, p)))
    a.subscribe("a", "submap", lambda s, p, t: None)
    time.sleep(0.3)
    for k in range(40):
        a.publish("a", "submap", bytes([k]) * 100, float(k))
    _wait(lambda: len(got) == 40, [a, b], 10.0)
    assert sorted(p[0] for s, p in got) == list(range(40)) and all(s == "a" for s, _ in got)
    assert a.endpoint.counts["dropped_by_link"] > 0 and a.endpoint.counts["resent"] > 0
    a.close(), b.close()


def test_a_robot_with_the_wrong_key_is_not_heard():
    a, b = _pair(27457)
    intruder = ZenohBus("a", ZenohParams(team="t", connect=["tcp/127.0.0.1:27457"]),
                        b"wrong-key-0123456789-xx")
    got = []
    b.subscribe("b", "submap", lambda s, p, t: got.append(p))
    time.sleep(0.5)
    intruder.publish("a", "submap", b"forged", 0.0)
    a.publish("a", "submap", b"real", 0.0)
    _wait(lambda: b.endpoint.counts["BadSignature"] >= 1 and got, [a, b])
    assert got == [b"real"] and b.endpoint.counts["BadSignature"] >= 1
    for bus in (a, b, intruder):
        bus.close()


def test_a_flood_waits_within_the_receive_budget_and_the_robot_still_hears_its_peer():
    """Issue 18: what arrives faster than the robot handles it waits under ``rx_budget_bytes``; past it,
    it is dropped and counted (``rx_overflow``), and the reliable layer recovers the genuine messages."""
    from dslam.comm.zenoh_bus import _session

    a = ZenohBus("a", ZenohParams(team="t", listen=["tcp/127.0.0.1:27467"]), KEY)
    b = ZenohBus("b", ZenohParams(team="t", listen=["tcp/127.0.0.1:27468"], connect=["tcp/127.0.0.1:27467"],
                                  rx_budget_bytes=1 << 20), KEY)
    a.p.reliable.nack_interval_s = b.p.reliable.nack_interval_s = 0.1
    a.p.reliable.heartbeat_interval_s = 0.1
    got = []
    b.subscribe("b", "submap", lambda s, p, t: got.append(p))
    stranger = _session(ZenohParams(team="t", connect=["tcp/127.0.0.1:27467"]))
    try:  # sessions left open would keep the test process from exiting
        junk = bytes(60_000)
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and b.endpoint.counts["rx_overflow"] < 50:
            for _ in range(20):  # 1.2 MB a round while b handles nothing, until the stranger's link is up
                stranger.put("t/x/submap", junk)
            time.sleep(0.05)
        a.publish("a", "submap", b"real", 0.0)
        assert b.endpoint.counts["rx_overflow"] >= 50 and b._rx_bytes <= 1 << 20
        _wait(lambda: got == [b"real"], [a, b], 10.0)
        assert got == [b"real"]
    finally:
        stranger.close()
        a.close(), b.close()


def test_a_program_that_fails_before_closing_its_buses_still_exits_with_its_error():
    import subprocess
    import sys

    script = f"""
from dslam.comm.zenoh_bus import ZenohBus, ZenohParams
a = ZenohBus("a", ZenohParams(team="t", listen=["tcp/127.0.0.1:27471"]), {KEY!r})
b = ZenohBus("b", ZenohParams(team="t", listen=["tcp/127.0.0.1:27472"], connect=["tcp/127.0.0.1:27471"]),
             {KEY!r})
b.subscribe("b", "submap", lambda s, p, t: None)
raise RuntimeError("failed with both buses open")
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert done.returncode == 1 and "failed with both buses open" in done.stderr
