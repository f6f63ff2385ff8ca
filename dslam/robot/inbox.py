"""A robot's peer inbox: every payload a peer sends passes here first.

It decodes the payload (the codec checks it), checks that the sender named inside is the peer that
sent it and a member of the team (the config's robots), drops a keyframe it already has from that peer,
counts what it drops by reason, hands the message on, journals it once it was handled without error, and
keeps one submap per peer keyframe. A loop a peer verified for us
(:class:`~dslam.comm.messages.LoopClosure`, on the loop topic, where those for other robots are ignored)
takes the same path and is counted; the robot's check drops a repeated one. A corrupted or hostile
payload is dropped with one log line and never reaches the rest of the robot; one that the robot fails
on is counted (``HandlerError``) and not journaled, so a resumed robot does not fail on it again. Its
config section is ``comm`` (the topics it listens on).
"""

from __future__ import annotations

import logging
from collections import Counter, defaultdict
from collections.abc import Callable

from dslam.comm.bus import Bus, count_drop
from dslam.comm.codec import DecodeError, decode
from dslam.comm.messages import TOPIC, LoopClosure, Message, MsgKind

log = logging.getLogger(__name__)

BURST_S = 60.0  # drops of one reason logged one by one; the rest only counted
Handler = Callable[[str, Message, float], None]  # sender, decoded message, robot-clock time (s)
Check = Callable[[Message], "tuple[str, str] | None"]  # a message -> (reason, why) it is unfit, or None


class PeerInbox:
    def __init__(self, name: str, send_variants, bus: Bus, handler: Handler, journal,
                 team: set[str] | None = None, check: Check = lambda m: None, max_per_s: float = 1e9):
        self.name, self.handler, self.journal = name, handler, journal
        self.max_per_s = max_per_s  # submaps and loops taken from one peer per second of robot time
        self._budget: dict[str, tuple[float, float]] = {}  # per peer: (tokens, robot time of the refill)
        self.team = team  # the robots a message may come from (None: any)
        self.check = check  # what the robot needs of a message beyond the codec: (reason, why) or None
        self.peer_submaps: dict[str, dict[int, Message]] = defaultdict(dict)
        self._seen: dict[str, set] = defaultdict(set)  # per peer, (keyframe id, message kind) handled
        self.rejected: Counter[str] = Counter()
        self.loops_taken: Counter[str] = Counter()  # loops a peer verified for us, by peer
        for v in send_variants:
            bus.subscribe(name, TOPIC[v.kind], self.on_payload)
        bus.subscribe(name, TOPIC[MsgKind.LOOP], self.on_payload)

    def on_payload(self, sender: str, payload: bytes, t: float) -> None:
        try:
            msg = decode(payload)
        except DecodeError as e:
            self.rejected[type(e).__name__] += 1
            log.warning("%s: dropped a message from %s: %s", self.name, sender, e)
            return
        if sender == self.name:
            self.rejected["OwnName"] += 1
            log.warning("%s: dropped a message sent under its own name", self.name)
            return
        if msg.header.robot != sender:
            self._drop("SenderMismatch", f"a message from {sender} claiming to be {msg.header.robot}")
            return
        if self.team is not None and sender not in self.team:
            self._drop("UnknownSender", f"a message from {sender}, not in the team")
            return
        loop = isinstance(msg, LoopClosure)
        if loop and msg.receiver != self.name:  # another robot's: not for us, nothing wrong with it
            return
        if not loop and (msg.header.keyframe_id, msg.kind) in self._seen[sender]:
            self._drop("RepeatedKeyframe", f"{sender}'s keyframe {msg.header.keyframe_id} again")
            return
        if not self._take(sender, t):
            self._drop("RateLimited", f"{sender}'s keyframe {msg.header.keyframe_id}: over "
                                      f"{self.max_per_s:g} messages a second")
            return
        try:
            if (unfit := self.check(msg)) is not None:
                self._drop(unfit[0], f"{sender}'s keyframe {msg.header.keyframe_id}: {unfit[1]}")
                return
            self.handler(sender, msg, t)
        except Exception as e:  # noqa: BLE001 (a peer's message must never stop the robot)
            self.rejected["HandlerError"] += 1
            log.error("%s: failed on %s's keyframe %d (%s: %s); message dropped", self.name, sender,
                      msg.header.keyframe_id, type(e).__name__, e)
            return
        if loop:
            self.loops_taken[sender] += 1
        else:
            self._seen[sender].add((msg.header.keyframe_id, msg.kind))
            self.peer_submaps[sender][msg.header.keyframe_id] = msg
        self.journal.message(sender, payload, t)

    def _take(self, sender: str, t: float) -> bool:
        """A token of ``sender``'s budget, if one is left: a bucket of ``BURST_S`` seconds' worth (what a
        link down for a minute delivers at once when it recovers), refilled at ``max_per_s``."""
        size = self.max_per_s * BURST_S
        tokens, then = self._budget.get(sender, (size, t))
        tokens = min(size, tokens + max(t - then, 0.0) * self.max_per_s)
        ok = tokens >= 1
        self._budget[sender] = (tokens - ok, max(t, then))
        return ok

    def _drop(self, reason: str, what: str) -> None:
        count_drop(self.rejected, reason, log, self.name, what)

    def counts(self) -> dict:
        return {"submaps_received": {s: len(m) for s, m in self.peer_submaps.items()},
                "loops_received": dict(self.loops_taken),
                "messages_rejected": dict(self.rejected),
                "peer_gnss_fixes": sum(m.header.gnss is not None for s in self.peer_submaps.values()
                                       for m in s.values())}
