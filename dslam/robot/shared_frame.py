"""How a robot's odometry frame reaches the reference robot's: the team's shared frame, transitively.

A robot joins the shared frame directly, through its back end's frame transform of the reference robot
(loops with it), or through any chain of robots that met: a peer that has joined says so in every
header it sends (:class:`dslam.comm.messages.SharedFrame`: its odometry frame in the reference's, and
over how many links), and a robot with a frame transform of that peer composes the two,

    T_reference_own = T_reference_peer @ inv(T_own_peer),

choosing the peer that reached the reference over the fewest links (then the first by name). Nothing is
stored composed: every call composes the latest frame a peer sent with the back end's latest frame
transform, so the chain follows both links as they improve. Frames are ``T_<to>_<from>``, 4x4, metres.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

from dslam.comm.codec import MAX_HOPS
from dslam.comm.messages import SharedFrame
from dslam.core.geometry import inv

log = logging.getLogger(__name__)

FrameTransform = Callable[[str], "np.ndarray | None"]  # peer -> T_own_peer (the back end's), or None


class FrameChain:
    """The robot's own name, the reference robot's, and the latest shared frame each peer sent."""

    def __init__(self, name: str, reference: str):
        self.name, self.reference = name, reference
        self.peers: dict[str, SharedFrame] = {}  # the latest shared frame each peer sent
        self.via: str | None = None  # the robot of the first link of the latest chain resolved

    def on_peer_frame(self, peer: str, frame: SharedFrame | None) -> None:
        """The shared frame in a header from ``peer``: ignored unless it is of our reference robot, and
        (logged) if it claims what cannot be, 0 links from a robot that is not the reference or more
        than ``MAX_HOPS``."""
        if frame is None or frame.reference != self.reference or peer == self.name:
            return
        if (frame.hops == 0) != (peer == self.reference) or frame.hops >= MAX_HOPS:
            log.warning("%s: ignored %s's shared frame over %d links", self.name, peer, frame.hops)
            return
        self.peers[peer] = frame

    def resolve(self, frame_transform: FrameTransform) -> SharedFrame | None:
        """This robot's place in the shared frame now, or None before any chain reaches the reference."""
        if self.name == self.reference:
            return SharedFrame(self.reference, np.eye(4), 0)
        T_own_ref = frame_transform(self.reference)
        if T_own_ref is not None:
            self.via = self.reference
            return SharedFrame(self.reference, inv(T_own_ref), 1)
        for peer in sorted(self.peers, key=lambda p: (self.peers[p].hops, p)):
            T_own_peer = frame_transform(peer)
            if T_own_peer is not None:
                f = self.peers[peer]
                self.via = peer
                return SharedFrame(self.reference, f.T_reference_odom @ inv(T_own_peer), f.hops + 1)
        return None
