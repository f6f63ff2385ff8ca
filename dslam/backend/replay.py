"""Feed one back end's recorded inputs (keyframes, loops with peers and own, peer fixes, removals: the
events of :mod:`dslam.backend.events`) into another: the same problem, solved by another back end, step
for step. Used to compare back ends on one run without re-running the robots."""

from __future__ import annotations

from collections.abc import Iterable

from dslam.backend.events import (
    BackendEvent,
    KeyframeAdded,
    LoopAdded,
    LoopRemoved,
    OwnLoopAdded,
    PeerGnssAdded,
)
from dslam.backend.graph import PoseGraphBackend


def apply(event: BackendEvent, backend: PoseGraphBackend) -> None:
    """Make on ``backend`` the call that recorded ``event``; ValueError for anything but a back-end event."""
    match event:
        case KeyframeAdded():
            backend.add_keyframe(event.k, event.T_odom_kf, event.gnss)
        case LoopAdded():
            backend.add_loop(event.peer, event.i, event.T_odom_peer_j, event.T_own_peer, j=event.j,
                             loop_id=event.loop_id)
        case OwnLoopAdded():
            backend.add_own_loop(event.i, event.j, event.T_i_j, loop_id=event.loop_id)
        case PeerGnssAdded():
            backend.add_peer_gnss(event.peer, event.T_odom_peer_j, event.gnss)
        case LoopRemoved():
            backend.remove_loop(event.loop_id)
        case _:
            raise ValueError(f"unknown back-end event {event!r}")


def replay(inputs: Iterable[BackendEvent], backend: PoseGraphBackend) -> PoseGraphBackend:
    """Apply ``inputs`` (a :attr:`PoseGraphBackend.inputs` list) to ``backend`` in order; returns it."""
    for event in inputs:
        apply(event, backend)
    return backend
