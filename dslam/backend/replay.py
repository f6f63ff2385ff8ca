"""Feed one back end's recorded inputs (keyframes, loops, removals) into another: the same problem, solved
by another back end, step for step. Used to compare back ends on one run without re-running the robots."""

from __future__ import annotations

from dslam.backend.graph import PoseGraphBackend


def replay(inputs: list[tuple], backend: PoseGraphBackend) -> PoseGraphBackend:
    """Apply ``inputs`` (a :attr:`PoseGraphBackend.inputs` list) to ``backend`` in order; returns it."""
    for item in inputs:
        kind, args = item[0], item[1:]
        if kind == "keyframe":
            backend.add_keyframe(*args)
        elif kind == "loop":
            peer, i, T_odom_peer_j, T_own_peer, j, loop_id = args
            backend.add_loop(peer, i, T_odom_peer_j, T_own_peer, j=j, loop_id=loop_id)
        elif kind == "peer_gnss":
            backend.add_peer_gnss(*args)
        elif kind == "remove":
            backend.remove_loop(*args)
        else:
            raise ValueError(f"unknown back-end input {kind!r}")
    return backend
