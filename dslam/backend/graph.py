"""What the sliding window and the global baseline share: keys, noise models, the factors of eq. 3 of
Han et al. 2024, and the bookkeeping of loops (added, and removed when PCM drops them).

Variables (all ``T_odom_*`` in this robot's odometry frame, metres and radians):
- ``x_k``: own keyframe k;
- ``t_p``: ``T_own_peer``, the pose of peer p's odometry frame in ours;
- ``q_n``: a peer keyframe expressed in our frame, tied to ``t_p`` by ``Between(t_p, q_n) = P_j``, the
  peer's own estimate of that keyframe from its message (E_f-like prior from the last shared estimate).
Keys are gtsam's ``symbol_shorthand`` (``X(k)`` is ``gtsam.symbol("x", k)``); ``r_n`` is the sliding
window's re-entry variable, ``e`` the GNSS one.

Factors: a prior on the first keyframe, odometry ``Between(x_{k-1}, x_k)``, robust loop factors
``Between(x_i, q_n) = T_own_peer`` with peers and ``Between(x_i, x_j) = T_i_j`` along the own path, and
a weak prior on each ``t_p`` where its first loop placed it (so that dropping a peer's last loop never
leaves the problem indeterminate). With GNSS fixes (optional,
the component :class:`dslam.backend.gnss_factors.GnssFactors` in :attr:`PoseGraphBackend.gnss`): ``e`` =
``T_own_enu`` and one factor per fix, on ``(x_k, e)`` for our own, on ``(t_p, e)`` for a peer's.
Subclasses decide how a problem is solved (:meth:`_solve`), which key stands for own keyframe i in a
loop (:meth:`_own_key`) and for a peer keyframe (:meth:`_peer_key`). Every call that changes the graph
is recorded in :attr:`PoseGraphBackend.inputs` as an event of :mod:`dslam.backend.events`.
"""

from __future__ import annotations

import logging
import time
from abc import ABC, abstractmethod

import gtsam
import numpy as np
from gtsam.symbol_shorthand import Q, R, T, X

from dslam.backend.events import (
    BackendEvent,
    KeyframeAdded,
    LoopAdded,
    LoopId,
    LoopRemoved,
    OwnLoopAdded,
    PeerGnssAdded,
)
from dslam.backend.gnss_factors import GnssFactors, GraphHooks
from dslam.backend.params import GraphParams, diagonal
from dslam.core.geometry import inv
from dslam.core.gnss import GnssObs

log = logging.getLogger(__name__)

class PoseGraphBackend(ABC):
    """One robot's pose graph; ``step_ms`` holds the time of every optimisation step (ms)."""

    def __init__(self, params: GraphParams):
        self.params = params
        self.PRIOR, self.ODOM, self.PEER, self.FRAME = (
            diagonal(s) for s in (params.prior_sigmas, params.odom_sigmas, params.peer_sigmas,
                                  params.frame_sigmas))
        huber = gtsam.noiseModel.mEstimator.Huber.Create(params.loop_huber_k)
        self.LOOP = gtsam.noiseModel.Robust.Create(huber, diagonal(params.loop_sigmas))
        self.odom: dict[int, np.ndarray] = {}  # own odometry poses, for chaining
        self.estimate: dict[int, np.ndarray] = {}  # latest estimate of every own keyframe ever added
        self.peers: dict[str, int] = {}
        self._frames: set[int] = set()  # keys of the frame variables (t_p, e) in the graph, shared with gnss
        self._next = {Q: 0, R: 0}  # next index of the fresh variables q_n and r_n
        self._loop_factors: dict[LoopId, list[int]] = {}  # factor indices of each named loop
        self.latest = -1
        self.step_ms: list[float] = []
        self.step_keyframes: list[int] = []  # own keyframes in the graph at each step
        self.inputs: list[BackendEvent] = []  # every call that changed the graph, in order (for replay)
        # the GNSS component, and all it reaches of this graph
        self.gnss = GnssFactors(params, GraphHooks(
            frames=self._frames, frame_key=self._peer_index, own_key=self._own_key,
            own_pose=lambda k: self.estimate[k], latest=lambda: self.latest, values=self._values,
            step=self._step))

    # -- what a back end decides ---------------------------------------------------------------------
    @abstractmethod
    def _solve(self, graph, values, stamps: dict[int, float], remove: list[int]) -> list[int]:
        """Add factors and values, remove factors by index, optimise; return the new factors' indices."""

    @abstractmethod
    def _values(self) -> gtsam.Values:
        """The current estimate of the variables in the graph."""

    @abstractmethod
    def _refresh(self, est: gtsam.Values) -> None:
        """Copy own keyframe estimates from ``est`` into :attr:`estimate`."""

    def _own_key(self, i: int, graph, values, stamps) -> int:
        return X(i)

    def _peer_key(self, peer: str, j: int | None) -> tuple[int, bool]:
        """Key of peer keyframe j in our graph, and whether it is new."""
        return self._fresh(Q), True

    # -- helpers -------------------------------------------------------------------------------------
    def _fresh(self, kind) -> int:
        """Key of a fresh variable of ``kind`` (``Q`` or ``R`` of gtsam's symbol_shorthand)."""
        n = self._next[kind]
        self._next[kind] += 1
        return kind(n)

    def _step(self, graph, values, stamps, remove=()) -> list[int]:
        t0 = time.perf_counter()
        idx = self._solve(graph, values, stamps, list(remove))
        self._refresh(self._values())
        self.step_ms.append(1000 * (time.perf_counter() - t0))
        self.step_keyframes.append(len(self.odom))
        return idx

    # -- inputs --------------------------------------------------------------------------------------
    def add_keyframe(self, k: int, T_odom_kf: np.ndarray, gnss: GnssObs | None = None) -> None:
        """Own keyframe ``k`` (consecutive ids) with its odometry pose ``T_odom_kf`` and, optionally, the
        GNSS fix of its scan."""
        self.inputs.append(KeyframeAdded(k, T_odom_kf, gnss))
        graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        if not self.odom:
            graph.add(gtsam.PriorFactorPose3(X(k), gtsam.Pose3(T_odom_kf), self.PRIOR))
            guess = T_odom_kf
        else:
            prev = k - 1
            delta = inv(self.odom[prev]) @ T_odom_kf
            graph.add(gtsam.BetweenFactorPose3(X(prev), X(k), gtsam.Pose3(delta), self.ODOM))
            guess = self.estimate[prev] @ delta
        values.insert(X(k), gtsam.Pose3(guess))
        self.odom[k], self.latest = T_odom_kf, k
        stamps, slots = {X(k): float(k)}, []
        if gnss is not None:
            self.estimate[k] = guess  # until the step below refreshes it
            self.gnss.add_own_fix(k, gnss)
            slots = self.gnss.tie(graph, values, stamps)
        self.gnss.step(graph, values, stamps, slots)

    def add_loop(self, peer: str, i: int, T_odom_peer_j: np.ndarray, T_own_peer: np.ndarray,
                 j: int | None = None, loop_id: LoopId | None = None) -> None:
        """Loop between own keyframe ``i`` and peer keyframe ``j``, whose pose in the peer's odometry frame is
        ``T_odom_peer_j``; ``T_own_peer`` is the peer keyframe's pose in keyframe i's frame. ``loop_id``
        names the loop for :meth:`remove_loop`."""
        self.inputs.append(LoopAdded(peer, i, T_odom_peer_j, T_own_peer, j, loop_id))
        graph, values, stamps = gtsam.NonlinearFactorGraph(), gtsam.Values(), {}
        own_key = self._own_key(i, graph, values, stamps)
        T_odom_own = self.estimate[i]
        t_key = self._peer_index(peer)
        if t_key in self._frames:
            T_own_frame_peer_frame = self._values().atPose3(t_key).matrix()
        else:  # first loop with this peer: initialise the frame transform from it
            T_own_frame_peer_frame = T_odom_own @ T_own_peer @ inv(T_odom_peer_j)
            values.insert(t_key, gtsam.Pose3(T_own_frame_peer_frame))
            graph.add(gtsam.PriorFactorPose3(t_key, gtsam.Pose3(T_own_frame_peer_frame), self.FRAME))
            self._frames.add(t_key)
        q_key = self._peer_keyframe(peer, j, T_own_frame_peer_frame, T_odom_peer_j, graph, values, stamps)
        stamps[t_key] = float(self.latest)
        first_loop_factor = graph.size()
        graph.add(gtsam.BetweenFactorPose3(own_key, q_key, gtsam.Pose3(T_own_peer), self.LOOP))
        idx = self._step(graph, values, stamps)
        if loop_id is not None:
            self._loop_factors[loop_id] = idx[first_loop_factor:]

    def add_own_loop(self, i: int, j: int, T_i_j: np.ndarray, loop_id: LoopId | None = None) -> None:
        """Loop between own keyframes ``i`` and ``j`` (both added already): ``T_i_j`` is keyframe j's pose in
        keyframe i's frame. ``loop_id`` names the loop for :meth:`remove_loop`."""
        self.inputs.append(OwnLoopAdded(i, j, T_i_j, loop_id))
        graph, values, stamps = gtsam.NonlinearFactorGraph(), gtsam.Values(), {}
        key_i = self._own_key(i, graph, values, stamps)
        key_j = self._own_key(j, graph, values, stamps)
        first_loop_factor = graph.size()
        graph.add(gtsam.BetweenFactorPose3(key_i, key_j, gtsam.Pose3(T_i_j), self.LOOP))
        idx = self._step(graph, values, stamps)
        if loop_id is not None:
            self._loop_factors[loop_id] = idx[first_loop_factor:]

    def remove_loop(self, loop_id: LoopId) -> bool:
        """Take a loop's factor out of the graph (PCM dropped it). False if it is no longer removable."""
        self.inputs.append(LoopRemoved(loop_id))
        idx = self._loop_factors.pop(loop_id, None)
        if not idx or not self._removable(idx):
            log.info("loop %s cannot be removed (unknown or already marginalised)", loop_id)
            return False
        self._step(gtsam.NonlinearFactorGraph(), gtsam.Values(), {}, remove=idx)
        return True

    def add_peer_gnss(self, peer: str, T_odom_peer_j: np.ndarray, gnss: GnssObs) -> None:
        """The fix a peer's submap carried, of the pose ``T_odom_peer_j`` in the peer's odometry frame (m)."""
        self.inputs.append(PeerGnssAdded(peer, T_odom_peer_j, gnss))
        self.gnss.add_peer_fix(peer, T_odom_peer_j, gnss)

    def _peer_keyframe(self, peer, j, T_own_frame, T_odom_peer_j, graph, values, stamps) -> int:
        """Key of peer keyframe ``j``: a new one enters at ``t_p * P_j``, tied to ``t_p`` by the peer's
        pose."""
        q_key, new = self._peer_key(peer, j)
        if new:
            values.insert(q_key, gtsam.Pose3(T_own_frame @ T_odom_peer_j))
            t_key = T(self.peers[peer])
            graph.add(gtsam.BetweenFactorPose3(t_key, q_key, gtsam.Pose3(T_odom_peer_j), self.PEER))
        stamps[q_key] = float(self.latest)
        return q_key

    def _peer_index(self, peer: str) -> int:
        """Key of ``t_p`` (registering the peer on first sight)."""
        if peer not in self.peers:
            self.peers[peer] = len(self.peers)
        return T(self.peers[peer])

    def _removable(self, idx: list[int]) -> bool:
        return True

    def finish(self) -> None:  # noqa: B027 (most back ends defer nothing)
        """The robot's data has ended (a back end that defers work does it now)."""

    # -- outputs -------------------------------------------------------------------------------------
    def frame_transform(self, peer: str) -> np.ndarray | None:
        """``T_own_peer`` frames: the peer's odometry frame in ours, or None before any loop with it."""
        if peer not in self.peers:
            return None
        key = T(self.peers[peer])
        return self._values().atPose3(key).matrix() if key in self._frames else None

    def enu_transform(self) -> np.ndarray | None:
        """``T_own_enu``: the team's ENU frame in our odometry frame, or None before GNSS fixes placed it."""
        return self.gnss.enu_transform()

    def trajectory(self) -> dict[int, np.ndarray]:
        """Latest estimate of every own keyframe."""
        return dict(self.estimate)
