import numpy as np
import pytest

from dslam.comm.envelope import BadSignature, Envelope, EnvKind, Malformed, Oversized, open_envelope, seal
from dslam.comm.reliable import ReliableEndpoint, ReliableParams

KEY = b"team-key-for-tests-0123456789"


class Wire:
    """A transport between endpoints with loss, duplication and reordering under test control."""

    def __init__(self, rng=None, loss=0.0, duplicate=0.0, reorder=False):
        self.ends, self.queue = [], []
        self.rng = rng or np.random.default_rng(0)
        self.loss, self.duplicate, self.reorder = loss, duplicate, reorder

    def sender(self, name):
        def send(topic, data):
            for _ in range(2 if self.rng.random() < self.duplicate else 1):
                if self.rng.random() >= self.loss:
                    self.queue.append((name, data))
        return send

    def flush(self):
        q, self.queue = self.queue, []
        if self.reorder:
            q = [q[i] for i in self.rng.permutation(len(q))]
        for name, data in q:
            for end in self.ends:
                if end.name != name:
                    end.on_raw(data)


def _pair(wire, params=ReliableParams(nack_interval_s=0.0, heartbeat_interval_s=0.0)):
    got = []
    a = ReliableEndpoint("a", KEY, wire.sender("a"), lambda e: None, params, first_seq=1000)
    b = ReliableEndpoint("b", KEY, wire.sender("b"), got.append, params, first_seq=5000)
    wire.ends += [a, b]
    return a, b, got


def test_losses_are_asked_for_again_and_recovered():
    wire = Wire(loss=0.3)
    a, b, got = _pair(wire)
    for k in range(100):
        a.send("submap", bytes([k % 256]) * 50)
        wire.flush()
    for _ in range(30):  # NACK / HEARTBEAT rounds until nothing is missing
        a.tick(), b.tick()
        wire.flush()
    assert sorted(e.seq for e in got) == list(range(1001, 1101))
    assert a.counts["resent"] > 0 and b.counts["nack_sent"] > 0


def test_duplicates_and_out_of_order_change_nothing():
    wire = Wire(duplicate=0.5, reorder=True)
    a, b, got = _pair(wire)
    for k in range(50):
        a.send("submap", bytes([k]))
    wire.flush()
    assert sorted(e.seq for e in got) == list(range(1001, 1051)) and len(got) == 50
    assert b.counts["duplicate"] > 0


def test_bad_replayed_and_oversized_messages_are_dropped_and_counted():
    wire = Wire()
    a, b, got = _pair(wire)
    a.send("submap", b"hello")
    wire.flush()
    good = a.history[1001][1]
    b.on_raw(good)  # a replay
    forged = seal(Envelope(EnvKind.DATA, "a", 2000, 0.0, "submap", b"evil"), b"not-the-team-key-000000")
    b.on_raw(forged)
    tampered = bytearray(good)
    tampered[-20] ^= 1  # in the encrypted payload
    b.on_raw(bytes(tampered))
    b.on_raw(b"DSE2" + b"\x00" * 5_000_000)
    b.on_raw(b"junk")
    assert [e.payload for e in got] == [b"hello"]
    assert b.counts["duplicate"] == 1 and b.counts["BadSignature"] == 2
    assert b.counts["Oversized"] == 1 and b.counts["Malformed"] == 1


def test_envelope_round_trip_and_errors():
    env = Envelope(EnvKind.DATA, "r0", 42, 1.5, "submap", b"payload")
    assert open_envelope(seal(env, KEY), KEY) == env
    with pytest.raises(BadSignature):
        open_envelope(seal(env, KEY), b"x" * 20)
    with pytest.raises(Malformed):
        open_envelope(b"ABCD" + b"\x00" * 80, KEY)
    with pytest.raises(Oversized):
        open_envelope(b"\x00" * (5 << 20), KEY)


# -- hostile and faulty peers (issue 18) ----------------------------------------------------------------
def _captured(first_seq, n=3):
    """Sealed data packets of an incarnation of "a" starting at ``first_seq``, as an eavesdropper keeps."""
    caps = []
    old = ReliableEndpoint("a", KEY, lambda t, d: caps.append(d), lambda e: None, first_seq=first_seq)
    for k in range(n):
        old.send("submap", bytes([k]))
    return caps


def _bounded(peer, limit=10_000):
    return len(peer.above) + len(peer.holes) < limit


def test_a_replayed_packet_of_an_earlier_incarnation_is_dropped_not_walked():
    old = _captured(1000)
    wire = Wire()
    a, b, got = _pair(wire)
    a.seq = a.first_seq = 1000 + (1 << 30)  # "a" restarted a while later: its numbers continue far above
    a.first_seq += 1
    a.send("submap", b"new")
    wire.flush()
    b.on_raw(old[1])  # the replay; before: the floor fell a billion numbers and every tick walked them
    b.tick(now=1e9)
    assert b.counts["stale"] == 1 and len(got) == 1 and _bounded(b.peers["a"])
    assert b.peers["a"].missing(256, 100000) == []


def test_forged_numbers_from_a_key_holder_keep_the_bookkeeping_bounded():
    wire = Wire()
    a, b, got = _pair(wire)
    a.send("submap", b"x")
    wire.flush()
    forged = ReliableEndpoint("a", KEY, lambda t, d: b.on_raw(d), lambda e: None, first_seq=(1 << 64) - 3)
    forged.send("submap", b"top")  # sequence 2^64 - 2
    forged.ctl_seq = 1 << 62
    forged._control(EnvKind.HEARTBEAT, __import__("struct").pack("<QQ", 0, (1 << 64) - 1))  # first = 0
    b.tick(now=1e9)
    gaps = b.peers["a"].missing(256, 100000)
    # numbers whose start time lies centuries ahead are forged: dropped, and "a" is still heard
    assert len(gaps) <= 256 and _bounded(b.peers["a"]) and b.counts["future"] == 2
    a.send("submap", b"still heard")
    wire.flush()
    assert got[-1].payload == b"still heard"


def test_replayed_and_repeated_nacks_resend_once_within_a_budget():
    import struct

    sent = []
    a = ReliableEndpoint("a", KEY, lambda t, d: sent.append(d), lambda e: None,
                         ReliableParams(resend_per_s=100), first_seq=1000)
    for k in range(300):
        a.send("submap", bytes([k % 256]))
    sent.clear()
    nacks = []
    b = ReliableEndpoint("b", KEY, lambda t, d: nacks.append(d), lambda e: None, first_seq=5000)
    a_seqs = [1001] * 200 + list(range(1001, 1201))  # repeats and 200 distinct numbers
    b._control(EnvKind.NACK, bytes([1]) + b"a" + struct.pack(f"<{len(a_seqs)}Q", *a_seqs))
    a.on_raw(nacks[0])
    a.on_raw(nacks[0])  # the same NACK replayed
    assert a.counts["replayed"] == 1
    assert len(sent) == a.counts["resent"] <= 100 and a.counts["resend_over_budget"] > 0
    assert len(set(sent)) == len(sent)  # each number at most once


def test_payloads_are_encrypted_under_a_key_of_the_team_key_and_the_team_name():
    """Issue 18: submaps, with absolute GNSS positions, travelled in plain text, and two teams sharing a
    key could inject into each other; version 1 envelopes are refused with their reason."""
    from dslam.comm.envelope import TeamCipher

    secret = b"lat 49.0114 lon 8.4165: the depot"
    env = Envelope(EnvKind.DATA, "r0", 7, 1.0, "submap", secret)
    alpha, bravo = TeamCipher(KEY, "alpha"), TeamCipher(KEY, "bravo")
    sealed = seal(env, alpha)
    assert secret not in sealed and KEY not in sealed
    assert open_envelope(sealed, alpha) == env
    with pytest.raises(BadSignature):
        open_envelope(sealed, bravo)  # same key, another team
    with pytest.raises(Malformed, match="version 1"):
        open_envelope(b"DSE1" + sealed[4:], alpha)


def test_no_state_is_kept_for_a_sender_outside_the_team():
    b = ReliableEndpoint("b", KEY, lambda t, d: None, lambda e: None, first_seq=5000, members={"a", "b"})
    for k in range(50):  # fifty made-up names, with the key
        stranger = ReliableEndpoint(f"x{k}", KEY, lambda t, d: b.on_raw(d), lambda e: None, first_seq=10)
        stranger.send("submap", b"?")
    assert b.peers == {} and b.counts["UnknownSender"] == 50


def test_review_findings_forged_control_numbers_old_captures_and_gaps_never_filled():
    import struct
    import time

    b = ReliableEndpoint("b", KEY, lambda t, d: None, lambda e: None, first_seq=5000)
    a = ReliableEndpoint("a", KEY, lambda t, d: b.on_raw(d), lambda e: None, first_seq=1000)
    forger = ReliableEndpoint("a", KEY, lambda t, d: b.on_raw(d), lambda e: None, first_seq=1000)
    forger.ctl_seq = (1 << 64) - 10  # a control number centuries ahead, under a's name
    forger._control(EnvKind.HEARTBEAT, struct.pack("<QQ", 1001, 1001))
    a.send("submap", b"x")
    a.ctl_seq = int(time.time() * 1000) << 20  # a's own control numbers: its start time, as in a real run
    a._control(EnvKind.HEARTBEAT, struct.pack("<QQ", 1001, 1001))
    assert b.counts["future"] == 1 and b.counts["replayed"] == 0  # a's genuine heartbeat still taken
    # a capture stamped an hour ago, replayed to a robot that has never heard its sender
    c = ReliableEndpoint("c", KEY, lambda t, d: None, lambda e: None, first_seq=7000)
    old = seal(Envelope(EnvKind.DATA, "a", 1001, time.time() - 3600, "submap", b"yesterday"), KEY)
    c.on_raw(old)
    assert c.counts["stale"] == 1 and c.peers == {}
    # a gap the sender can no longer fill: given up once the window above it is full
    got = []
    d = ReliableEndpoint("d", KEY, lambda t, d_: None, got.append, ReliableParams(reorder_window=64), 9000)
    e = ReliableEndpoint("e", KEY, lambda t, data: None if e.seq == 3002 else d.on_raw(data), lambda x: None,
                         first_seq=3000)
    for _ in range(200):
        e.send("submap", b".")
    assert d.counts["lost"] == 1 and len(d.peers["e"].above) <= 64 and len(got) == 199
