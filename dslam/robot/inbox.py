"""A robot's peer inbox: every payload a peer sends passes here first.

It decodes the payload (the codec checks it), checks that the sender named inside is the peer that
sent it, counts what it drops by reason, journals what it accepts, keeps the latest submap of each
peer keyframe, and hands the message on. A corrupted or hostile payload is dropped with one log line
and never reaches the rest of the robot. Its config section is ``comm`` (the topics it listens on).
"""

from __future__ import annotations

import logging
from collections import Counter, defaultdict
from collections.abc import Callable

from dslam.comm.bus import Bus
from dslam.comm.codec import DecodeError, decode
from dslam.comm.messages import TOPIC, Message

log = logging.getLogger(__name__)

Handler = Callable[[str, Message, float], None]  # sender, decoded message, robot-clock time (s)


class PeerInbox:
    def __init__(self, name: str, send_variants, bus: Bus, handler: Handler, journal):
        self.name, self.handler, self.journal = name, handler, journal
        self.peer_submaps: dict[str, dict[int, Message]] = defaultdict(dict)
        self.rejected: Counter[str] = Counter()
        for v in send_variants:
            bus.subscribe(name, TOPIC[v.kind], self.on_payload)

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
            self.rejected["SenderMismatch"] += 1
            log.warning("%s: dropped a message from %s claiming to be %s",
                        self.name, sender, msg.header.robot)
            return
        self.peer_submaps[sender][msg.header.keyframe_id] = msg
        self.journal.message(sender, payload, t)
        self.handler(sender, msg, t)

    def counts(self) -> dict:
        return {"submaps_received": {s: len(m) for s, m in self.peer_submaps.items()},
                "messages_rejected": dict(self.rejected),
                "peer_gnss_fixes": sum(m.header.gnss is not None for s in self.peer_submaps.values()
                                       for m in s.values())}
