"""A real robot on a real Zenoh pair on loopback, driven by hostile and faulty peers (issue 18, point 2):
replayed captures, forged sequence numbers, NACK floods, absurd and oversized submaps, strangers and
repeated ids. Each case ends with the robot running (a good submap after it is still taken), memory growth
under a stated bound, and the message counted by reason where summary.json reads it (the inbox's
``messages_rejected``, the bus endpoint's counts under ``net.bus``)."""

import struct
import time
import tracemalloc

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dslam.comm.codec import encode
from dslam.comm.envelope import EnvKind
from dslam.comm.messages import TOPIC, Header, MsgKind, Submap25D
from dslam.comm.zenoh_bus import ZenohBus, ZenohParams
from dslam.config.loader import validate
from dslam.robot import Robot

KEY = b"9f1c2b7e5a3d4c6b8e0f1a2b3c4d5e6f"
TOPIC25 = TOPIC[MsgKind.SUBMAP_25D]
CFG = validate({"robots": [{"name": "r0", "start": 0, "stop": 10}, {"name": "r1", "start": 0, "stop": 10}],
                "comm": {"zenoh": {"team": "t"}}})
# bytes the process may grow by over a case: the hostile sender's own encoding of a 1024 x 1024 grid runs
# in this process too (float64 temporaries: about 100 MB measured, 153 MB peak with the receiver's decoding)
MEMORY_BOUND = 300e6


def submap(robot="r1", kf=0, side=100, height=1.0, T=None):
    return encode(Submap25D(Header(robot, kf, 1.0, np.eye(4) if T is None else T), 1.0,
                            np.full((side, side), height, np.float32), np.ones((side, side), bool)))


@pytest.fixture(scope="module")
def team():
    """r0, a real robot on its bus, and r1, a team member's bus that the cases make misbehave."""
    port = 29150
    bus0 = ZenohBus("r0", ZenohParams(team="t", listen=[f"tcp/127.0.0.1:{port}"]), KEY)
    bus1 = ZenohBus("r1", ZenohParams(team="t", connect=[f"tcp/127.0.0.1:{port}"]), KEY)
    robot = Robot("r0", CFG, bus0)
    bus1.subscribe("r1", TOPIC25, lambda *a: None)
    time.sleep(0.6)
    yield robot, bus0, bus1
    bus0.close(), bus1.close()


def pump(buses, seconds=0.6):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for b in buses:
            b.step(0.0)
        time.sleep(0.02)


def still_running(robot, bus0, bus1, kf):
    """A good submap after the case is taken."""
    bus1.publish("r1", TOPIC25, submap(kf=kf), 0.0)
    pump([bus0, bus1])
    return kf in robot.inbox.peer_submaps["r1"]


def case(robot, bus0, bus1, send, kf):
    tracemalloc.start()
    send()
    pump([bus0, bus1])
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < MEMORY_BOUND, peak
    assert still_running(robot, bus0, bus1, kf)


def test_absurd_submaps_strangers_and_repeats_over_the_network(team):
    robot, bus0, bus1 = team
    far = np.eye(4)
    far[1, 3] = 1e9
    stranger = ZenohBus("r9", ZenohParams(team="t", connect=["tcp/127.0.0.1:29150"]), KEY)
    time.sleep(0.4)

    def send():
        bus1.publish("r1", TOPIC25, submap(kf=100, side=1024), 0.0)  # 49 s and 15.5 GB before
        bus1.publish("r1", TOPIC25, submap(kf=101, T=far), 0.0)
        for _ in range(5):
            bus1.publish("r1", TOPIC25, submap(kf=102), 0.0)  # one keyframe, again and again
        stranger.publish("r9", TOPIC25, submap(robot="r9", kf=1), 0.0)
        pump([bus0, bus1, stranger])

    case(robot, bus0, bus1, send, kf=103)
    rejected = robot.inbox.counts()["messages_rejected"]
    assert rejected["GridMismatch"] == 1 and rejected["LimitExceeded"] == 1
    assert rejected["RepeatedKeyframe"] == 4 and rejected["UnknownSender"] == 1
    stranger.close()


def test_replays_forged_numbers_and_nack_floods_over_the_network(team):
    robot, bus0, bus1 = team
    captured = []
    real = bus1.endpoint.raw_send

    def tap(topic, data):  # the eavesdropper's capture
        captured.append((topic, data))
        real(topic, data)

    bus1.endpoint.raw_send = tap
    bus1.publish("r1", TOPIC25, submap(kf=200), 0.0)
    pump([bus0, bus1], 0.3)
    bus1.endpoint.raw_send = real
    data_topic, data = next(c for c in captured if c[0] == TOPIC25)

    def send():
        for _ in range(20):  # the eavesdropper replays a data packet
            real(data_topic, data)
        e = bus1.endpoint
        e.seq = (1 << 64) - 3  # a key holder forges the top numbers and an incarnation from 0
        e.send(TOPIC25, submap(kf=201))
        e._control(EnvKind.HEARTBEAT, struct.pack("<QQ", 0, (1 << 64) - 1))
        nack = bytes([2]) + b"r0" + struct.pack("<256Q", *([bus0.endpoint.seq] * 256))
        for _ in range(100):  # a NACK flood, each listing one number 256 times
            e._control(EnvKind.NACK, nack)
        e.seq = bus1.endpoint.first_seq + 10  # back to its own numbers
        pump([bus0, bus1])

    before = bus0.endpoint.counts["resent"]
    case(robot, bus0, bus1, send, kf=202)
    c = bus0.endpoint.counts
    assert c["duplicate"] >= 20 and c["future"] >= 2  # the forged data packet and heartbeat
    assert c["resent"] - before <= 100  # each NACK: one number, once
    assert all(len(p.above) + len(p.holes) < 10_000 for p in bus0.endpoint.peers.values())


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(side=st.sampled_from([1, 7, 64, 99, 101, 512]), height=st.floats(0, 655),
       x=st.floats(-1e12, 1e12), kf=st.integers(1000, 2000))
def test_any_submap_a_member_sends_is_taken_or_dropped_by_reason(team, side, height, x, kf):
    robot, bus0, bus1 = team
    T = np.eye(4)
    T[0, 3] = x
    before = sum(robot.inbox.rejected.values()) + len(robot.inbox.peer_submaps["r1"])
    bus1.publish("r1", TOPIC25, submap(kf=kf, side=side, height=height, T=T), 0.0)
    def counted():
        return sum(robot.inbox.rejected.values()) + len(robot.inbox.peer_submaps["r1"])

    end = time.monotonic() + 5.0
    while counted() == before and time.monotonic() < end:
        pump([bus0, bus1], 0.05)
    assert counted() == before + 1  # taken, or dropped and counted by its reason: once
