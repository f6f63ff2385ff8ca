"""What changed a back end's graph, as data: one event per call of the public back-end API that adds to
or removes from the graph (:class:`dslam.backend.graph.PoseGraphBackend`). A back end records them, in
order, in ``inputs``; :func:`dslam.backend.replay.replay` feeds them to another back end.

Frames: ``odom`` is this robot's odometry frame, ``odom_peer`` the peer's; ``kf`` an own keyframe's LiDAR
frame, ``peer_j`` peer keyframe j's; ``enu`` the team's local east-north-up frame. Poses are 4x4
homogeneous matrices ``T_<to>_<from>`` (a point in ``<from>`` mapped into ``<to>``), translations in
metres. Arrays are kept as passed, not copied: ``frozen`` stops rebinding a field, not writing into it.

Events compare by identity (``eq=False``): their fields hold numpy arrays, which have no single truth value.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass

import numpy as np

from dslam.core.gnss import GnssObs

#: Names a loop for :meth:`~dslam.backend.graph.PoseGraphBackend.remove_loop`; the robot uses the tuple
#: ``(peer, i, j)`` (peer name, own keyframe id, peer keyframe id), tests also plain strings.
LoopId = Hashable


@dataclass(frozen=True, eq=False)
class KeyframeAdded:
    """``add_keyframe``: own keyframe ``k`` (consecutive ids from the first) at its odometry pose.

    - ``k``: own keyframe id;
    - ``T_odom_kf``: (4, 4) the keyframe's pose in our odometry frame, from the front end (m);
    - ``gnss``: the GNSS fix of the keyframe's scan (position in ``enu``, m), or None.
    """

    k: int
    T_odom_kf: np.ndarray
    gnss: GnssObs | None = None


@dataclass(frozen=True, eq=False)
class LoopAdded:
    """``add_loop``: a loop between own keyframe ``i`` and peer keyframe ``j``.

    - ``peer``: the peer robot's name;
    - ``i``: own keyframe id;
    - ``T_odom_peer_j``: (4, 4) peer keyframe j's pose in the peer's odometry frame, from its message (m);
    - ``T_own_peer``: (4, 4) peer keyframe j's pose in own keyframe i's frame (``T_kf_peer_j``), the
      loop's measurement (m);
    - ``j``: peer keyframe id, or None when unknown (then the peer keyframe is never shared by two loops);
    - ``loop_id``: names the loop for a later :class:`LoopRemoved`, or None (then it cannot be removed).
    """

    peer: str
    i: int
    T_odom_peer_j: np.ndarray
    T_own_peer: np.ndarray
    j: int | None = None
    loop_id: LoopId | None = None


@dataclass(frozen=True, eq=False)
class OwnLoopAdded:
    """``add_own_loop``: a loop between own keyframes ``i`` and ``j`` (an intra-robot loop).

    - ``i``, ``j``: own keyframe ids;
    - ``T_i_j``: (4, 4) keyframe j's pose in keyframe i's frame, the loop's measurement (m);
    - ``loop_id``: names the loop for a later :class:`LoopRemoved`, or None (then it cannot be removed).
    """

    i: int
    j: int
    T_i_j: np.ndarray
    loop_id: LoopId | None = None


@dataclass(frozen=True, eq=False)
class PeerGnssAdded:
    """``add_peer_gnss``: the GNSS fix that a peer's submap carried.

    - ``peer``: the peer robot's name;
    - ``T_odom_peer_j``: (4, 4) pose of the peer keyframe the fix is of, in the peer's odometry frame (m);
    - ``gnss``: the fix (position in ``enu`` and 1-sigmas, m).
    """

    peer: str
    T_odom_peer_j: np.ndarray
    gnss: GnssObs


@dataclass(frozen=True, eq=False)
class LoopRemoved:
    """``remove_loop``: the loop named ``loop_id`` leaves the graph (PCM dropped it). Recorded whether or not
    the back end could still remove it."""

    loop_id: LoopId


#: Every kind of back-end input; :func:`dslam.backend.replay.replay` handles each.
BackendEvent = KeyframeAdded | LoopAdded | OwnLoopAdded | PeerGnssAdded | LoopRemoved
