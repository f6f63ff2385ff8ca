"""Sequence numbers, duplicate and replay rejection, and recovery of lost messages over any transport.

Every DATA message a robot sends carries its next sequence number and stays in a bounded history. A
receiver tracks, per sender, the highest contiguous number seen and the numbers seen above it; a number
seen before is a duplicate (a network echo or a replay) and is dropped, counted. Gaps are asked for
again with a NACK every ``nack_interval_s``; each sender announces its latest number in a HEARTBEAT
every ``heartbeat_interval_s``, so losses at the tail are noticed too. The addressee of a NACK resends
what it still holds. Out-of-order arrivals are delivered as they come (submaps are independent).

A sender's numbers start from its start time in milliseconds times 2^20, so a restarted robot continues
above its old numbers; a jump of more than ``max_gap`` is taken as a new incarnation (no NACK storm).

Nothing a peer sends makes the bookkeeping grow without bound (issue 18): a number more than
``reorder_window`` below a peer's first one is a replay of an older incarnation and is dropped
(``stale``); the numbers still missing are at most ``reorder_window`` below and ``max_gap`` above what
was seen, and a NACK lists at most ``max_nack`` of them. Control messages (NACK, HEARTBEAT) carry their
own increasing number per sender, so a replayed one is dropped (``replayed``); a NACK's numbers are
resent once each, within a budget of ``resend_per_s`` per requesting peer (``resend_over_budget``). A
number is a start time in its top bits, so one whose time lies more than ``max_future_s`` ahead is forged
and dropped (``future``): else one forged packet numbered near 2^64 would make every later genuine number
look like a replay of an older incarnation. On first contact with a sender, a message stamped more than
``max_age_s`` ago is a replayed capture (``stale``). A gap that is never filled (the sender no longer
holds the message) is given up once ``reorder_window`` numbers above it were seen (``lost``), so the
numbers seen above the floor stay bounded too.
"""

from __future__ import annotations

import logging
import struct
import time
from collections import Counter, OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

from pydantic import BaseModel, ConfigDict, Field

from dslam.comm.bus import count_drop
from dslam.comm.envelope import Envelope, EnvelopeError, EnvKind, open_envelope, seal

log = logging.getLogger(__name__)
CONTROL_TOPIC = "ctl"


class ReliableParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    history: int = Field(20000, ge=1, description="sent messages kept for resending")
    nack_interval_s: float = Field(0.5, ge=0)
    heartbeat_interval_s: float = Field(1.0, ge=0)
    max_nack: int = Field(256, ge=1, description="sequence numbers asked for in one NACK")
    max_gap: int = Field(100000, ge=1)
    reorder_window: int = Field(4096, ge=0, description="numbers accepted below a peer's first one")
    resend_per_s: float = Field(2000.0, gt=0, description="messages resent per second to one peer")
    max_future_s: float = Field(300.0, gt=0, description="a number whose start time (its top bits) lies "
                                "further ahead of our clock is forged (future); clocks agree to minutes")
    max_age_s: float = Field(300.0, gt=0, description="on first contact, a message stamped longer ago is "
                             "a replayed capture (stale)")


@dataclass
class _Peer:
    floor: int  # every number from `start` to floor has been seen
    above: set[int] = field(default_factory=set)  # seen above floor
    announced: int = 0
    start: int = 0  # the first number seen
    early: int | None = None  # the incarnation's first number, when a heartbeat put it below `start`
    holes: set[int] = field(default_factory=set)  # numbers in [early, start) not seen yet

    def begins_at(self, first: int, window: int) -> bool:
        """The sender's incarnation began at ``first``: the numbers before our first contact are missing.
        False (nothing changes) when ``first`` lies more than ``window`` below: an older incarnation."""
        low = self.start if self.early is None else self.early
        if first >= low:
            return True
        if self.start - first > window:
            return False
        self.holes |= set(range(first, low))
        self.early = first
        return True

    def seen(self, seq: int) -> bool:
        if seq < self.start:
            return self.early is not None and seq >= self.early and seq not in self.holes
        return seq <= self.floor or seq in self.above

    def add(self, seq: int) -> None:
        if seq < self.start:
            self.holes.discard(seq)
            return
        self.above.add(seq)
        while self.floor + 1 in self.above:
            self.floor += 1
            self.above.discard(self.floor)

    def give_up_gap(self) -> int:
        """Move the floor over the lowest gap (its numbers are counted lost); how many numbers it held."""
        lowest = min(self.above)
        lost = lowest - self.floor - 1
        self.floor = lowest - 1
        self.add(lowest)  # moves the floor on over it and what follows it contiguously
        return lost

    def missing(self, limit: int, span: int) -> list[int]:
        """Up to ``limit`` numbers not seen, lowest first, at most ``span`` above the floor."""
        out = sorted(self.holes)[:limit]
        top = min(max([self.announced, *self.above]) if (self.above or self.announced) else self.floor,
                  self.floor + span)
        s = self.floor + 1
        while s <= top and len(out) < limit:
            if s not in self.above:
                out.append(s)
            s += 1
        return out


def _pack_nack(addressee: str, seqs: list[int]) -> bytes:
    a = addressee.encode()
    return bytes([len(a)]) + a + struct.pack(f"<{len(seqs)}Q", *seqs)


def _unpack_nack(payload: bytes) -> tuple[str, list[int]]:
    n = payload[0]
    rest = payload[1 + n :]
    if len(rest) % 8:
        raise ValueError("NACK payload is not a list of u64")
    return payload[1 : 1 + n].decode(), list(struct.unpack(f"<{len(rest) // 8}Q", rest))


class ReliableEndpoint:
    """One robot's end: ``raw_send(topic, bytes)`` puts bytes on the transport; ``deliver(envelope)``
    receives each new DATA envelope once."""

    def __init__(self, name: str, key: bytes, raw_send: Callable[[str, bytes], None],
                 deliver: Callable[[Envelope], None], params: ReliableParams = ReliableParams(),
                 first_seq: int | None = None, members: set[str] | None = None):
        self.name, self.key, self.raw_send, self.deliver, self.p = name, key, raw_send, deliver, params
        self.members = members  # the team's robots: no state is kept for any other sender (None: any)
        self.seq = int(time.time() * 1000) << 20 if first_seq is None else first_seq
        self.first_seq = self.seq + 1
        self.history: OrderedDict[int, tuple[str, bytes]] = OrderedDict()  # seq -> (topic, sealed bytes)
        self.peers: dict[str, _Peer] = {}
        self.counts: Counter[str] = Counter()
        self._last_nack = self._last_beat = 0.0
        self.ctl_seq = self.seq  # control messages' own numbers, increasing across incarnations too
        self._ctl_seen: dict[str, int] = {}  # per sender, the last control number taken
        self._budget: dict[str, tuple[float, float]] = {}  # per requester: (tokens, time of refill)

    # -- sending -------------------------------------------------------------------------------------
    def send(self, topic: str, payload: bytes) -> int:
        self.seq += 1
        data = seal(Envelope(EnvKind.DATA, self.name, self.seq, time.time(), topic, payload), self.key)
        self.history[self.seq] = (topic, data)
        while len(self.history) > self.p.history:
            self.history.popitem(last=False)
        self.raw_send(topic, data)
        self.counts["sent"] += 1
        return self.seq

    def _control(self, kind: EnvKind, payload: bytes) -> None:
        self.ctl_seq += 1
        self.raw_send(CONTROL_TOPIC, seal(Envelope(kind, self.name, self.ctl_seq, time.time(), CONTROL_TOPIC,
                                                   payload), self.key))

    def tick(self, now: float | None = None) -> None:
        """Ask for gaps and announce our latest number, each at its interval."""
        now = time.monotonic() if now is None else now
        if now - self._last_nack >= self.p.nack_interval_s:
            self._last_nack = now
            for sender, peer in self.peers.items():
                gaps = peer.missing(self.p.max_nack, self.p.max_gap)
                if gaps:
                    self._control(EnvKind.NACK, _pack_nack(sender, gaps))
                    self.counts["nack_sent"] += 1
                    self.counts["nack_seqs"] += len(gaps)
        if now - self._last_beat >= self.p.heartbeat_interval_s and self.history:
            self._last_beat = now
            self._control(EnvKind.HEARTBEAT, struct.pack("<QQ", self.first_seq, self.seq))

    # -- receiving -----------------------------------------------------------------------------------
    def on_raw(self, data: bytes) -> None:
        try:
            env = open_envelope(data, self.key)
        except EnvelopeError as e:
            self._dropped(type(e).__name__, f"an envelope: {e}")
            return
        if env.sender == self.name:
            return
        if self.members is not None and env.sender not in self.members:
            self._dropped("UnknownSender", f"a message from {env.sender}, not in the team")
            return
        if env.kind is not EnvKind.DATA:
            if self._from_the_future(env.seq):
                return
            if env.seq <= self._ctl_seen.get(env.sender, -1):
                self.counts["replayed"] += 1
                return
            self._ctl_seen[env.sender] = env.seq
        try:
            if env.kind is EnvKind.DATA:
                self._data(env)
            elif env.kind is EnvKind.NACK:
                addressee, seqs = _unpack_nack(env.payload)
                if addressee == self.name:
                    self._resend(env.sender, seqs)
            elif env.kind is EnvKind.HEARTBEAT:
                first, latest = struct.unpack("<QQ", env.payload)
                if self._from_the_future(latest) or first > latest:
                    return
                peer = self._peer(env.sender, latest)
                peer.announced = max(peer.announced, latest)
                if not peer.begins_at(first, self.p.reorder_window):
                    self.counts["stale"] += 1
        except (ValueError, IndexError, struct.error, UnicodeDecodeError) as e:
            self._dropped("Malformed", f"a control message from {env.sender}: {e}")

    def _dropped(self, reason: str, what: str) -> None:
        count_drop(self.counts, reason, log, self.name, what)

    def _from_the_future(self, seq: int) -> bool:
        if (seq >> 20) / 1000.0 > time.time() + self.p.max_future_s:
            self.counts["future"] += 1
            return True
        return False

    def _peer(self, sender: str, seq: int) -> _Peer:
        peer = self.peers.get(sender)
        if peer is None or seq - max(peer.floor, peer.announced, *peer.above) > self.p.max_gap:
            peer = self.peers[sender] = _Peer(floor=seq - 1, start=seq)  # first contact or a new incarnation
        return peer

    def _data(self, env: Envelope) -> None:
        if self._from_the_future(env.seq):
            return
        if env.sender not in self.peers and env.stamp < time.time() - self.p.max_age_s:
            self.counts["stale"] += 1  # a capture replayed to a robot that has not heard the sender yet
            return
        peer = self._peer(env.sender, env.seq)
        if peer.seen(env.seq):
            self.counts["duplicate"] += 1
            return
        if env.seq < peer.start and not peer.begins_at(env.seq, self.p.reorder_window):
            self.counts["stale"] += 1  # far older than our first contact: an earlier incarnation's
            return
        peer.add(env.seq)
        if len(peer.above) > self.p.reorder_window:  # a gap nobody fills any more: give it up
            self.counts["lost"] += peer.give_up_gap()
        self.counts["delivered"] += 1
        self.deliver(env)

    def _resend(self, requester: str, seqs: list[int]) -> None:
        """Resend what we hold of ``seqs`` (each once, at most ``max_nack``), within ``requester``'s
        budget of ``resend_per_s`` (a burst of one second's worth)."""
        now = time.monotonic()
        tokens, then = self._budget.get(requester, (self.p.resend_per_s, now))
        tokens = min(self.p.resend_per_s, tokens + (now - then) * self.p.resend_per_s)
        for s in sorted(set(seqs))[: self.p.max_nack]:
            kept = self.history.get(s)
            if kept is None:
                continue
            if tokens < 1:
                self.counts["resend_over_budget"] += 1
                continue
            tokens -= 1
            self.raw_send(*kept)
            self.counts["resent"] += 1
        self._budget[requester] = (tokens, now)


def peers_state(endpoint: ReliableEndpoint) -> dict:
    """What an endpoint has seen of each sender, as plain JSON-able data (for a checkpoint)."""
    return {name: {"floor": p.floor, "above": sorted(p.above), "announced": p.announced, "start": p.start,
                   "early": p.early, "holes": sorted(p.holes)}
            for name, p in endpoint.peers.items()}


def restore_peers(endpoint: ReliableEndpoint, state: dict) -> None:
    for name, d in state.items():
        early = d.get("early")
        endpoint.peers[name] = _Peer(int(d["floor"]), set(int(v) for v in d["above"]), int(d["announced"]),
                                     int(d["start"]), None if early is None else int(early),
                                     set(int(v) for v in d.get("holes", [])))
