"""GNSS in the pose graph: one variable ``e`` = ``T_own_enu`` (the team's ENU frame in this robot's odometry
frame) and one factor per fix, tying a position known in some frame variable to the fix.

A fix ``g`` (in ``enu``, m) of a point ``p`` known in the frame of variable ``F`` (``F`` in our odometry
frame) says ``F * p = e * g``. For an own keyframe ``F = x_k`` and ``p = 0`` (the LiDAR origin); for a
peer's keyframe ``F = t_p`` (the peer's odometry frame in ours) and ``p`` its position in the peer's frame,
from the submap that carried the fix. So a peer's fixes place its frame in ours without any loop, the way
RTK initialises the robots of Han et al. 2024. ``t_p`` and ``e`` never leave a sliding window, so a peer's
fix factors are not marginalised; past ``gnss_peer_fixes_kept`` the older ones are folded into one linear
factor on ``(t_p, e)`` (gtsam ``LinearContainerFactor``), which keeps their information and bounds the
graph. Each fold linearises every folded fix again at the current estimate: ENU coordinates are up to
kilometres from ``e``'s origin, so a linearisation kept from an early, less certain ``e`` would be off
by centimetres (measured: 11 cm in height on the quick windows, folding every 3 fixes).
(Tying a peer fix to a fresh peer keyframe variable instead, marginalised with the window, trips gtsam
4.3's IncrementalFixedLagSmoother: "Asking to remove variables from the variable index that are not
unused", with loops and own fixes in the same window.)

Before its first factor a frame variable (``e``, or ``t_p``) is initialised by a 4-DoF fit (x, y, z, yaw)
of the positions to the fixes once they spread over ``min_spread_m``, with a weak prior that keeps roll and
pitch (odometry frames start level on a road) and the fit's yaw and offset from being unobservable while
the fixes lie on a line.
"""

from __future__ import annotations

from collections import deque

import gtsam
import numpy as np

from dslam.geometry import align_xyz_yaw, inv, skew
from dslam.gnss import GnssObs

E_KEY = gtsam.symbol("e", 0)


def gnss_error(T_own_F: np.ndarray, T_own_enu: np.ndarray, p_F: np.ndarray, g_enu: np.ndarray,
               jacobians: bool = False):
    """Residual ``F p - e g`` (3,) in our odometry frame (m), and optionally its Jacobians (3x6 each)
    with respect to gtsam's right-perturbation tangent of ``F`` and ``e`` (rotation first)."""
    R_F, R_e = T_own_F[:3, :3], T_own_enu[:3, :3]
    err = R_F @ p_F + T_own_F[:3, 3] - (R_e @ g_enu + T_own_enu[:3, 3])
    if not jacobians:
        return err, None, None
    H_F = np.hstack([-R_F @ skew(p_F), R_F])
    H_e = np.hstack([R_e @ skew(g_enu), -R_e])
    return err, H_F, H_e


def gnss_factor(frame_key: int, p_F: np.ndarray, obs: GnssObs, huber_k: float,
                T_own_enu: np.ndarray | None = None) -> gtsam.CustomFactor:
    """A robust factor between frame variable ``frame_key`` and ``e`` for one fix (sigmas from the fix);
    with ``T_own_enu`` given, a factor on ``frame_key`` alone with ``e`` held there."""
    noise = gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Huber.Create(huber_k),
                                           gtsam.noiseModel.Diagonal.Sigmas(np.asarray(obs.sigmas, float)))
    p_F, g = np.asarray(p_F, float), np.asarray(obs.p_enu, float)

    def error(this: gtsam.CustomFactor, values: gtsam.Values, H):
        T_F = values.atPose3(this.keys()[0]).matrix()
        T_e = values.atPose3(this.keys()[1]).matrix() if T_own_enu is None else T_own_enu
        err, H_F, H_e = gnss_error(T_F, T_e, p_F, g, jacobians=H is not None)
        if H is not None:
            H[0] = H_F
            if T_own_enu is None:
                H[1] = H_e
        return err

    return gtsam.CustomFactor(noise, [frame_key] if T_own_enu is not None else [frame_key, E_KEY], error)


def spread_m(points: np.ndarray) -> float:
    """Largest horizontal distance of the points from their first one (m)."""
    p = np.asarray(points, float).reshape(-1, 3)
    return float(np.linalg.norm(p[:, :2] - p[0, :2], axis=1).max()) if len(p) else 0.0


class GnssGraph:
    """The GNSS part of :class:`dslam.backend.graph.PoseGraphBackend` (a mixin: it uses the back end's
    ``params``, ``inputs``, ``peers``, ``_frames``, ``_own_key``, ``_values`` and ``_step``)."""

    def _init_gnss(self) -> None:
        self._gnss_own: list[tuple[int, GnssObs]] = []  # fixes waiting for ``e`` to be placed
        self._gnss_peer: dict[str, list[tuple[np.ndarray, GnssObs]]] = {}  # waiting for ``e`` or ``t_p``
        # a peer's fix factors in the graph: (factor index, position in the peer's frame, fix)
        self._peer_fix_factors: dict[str, deque[tuple[int, np.ndarray, GnssObs]]] = {}
        self._peer_fix_folded: dict[str, list[tuple[np.ndarray, GnssObs]]] = {}  # the fixes folded so far
        self._peer_fix_summary: dict[str, int] = {}  # index of the linear factor holding them

    def add_peer_gnss(self, peer: str, T_odom_peer_j: np.ndarray, gnss: GnssObs) -> None:
        """The fix a peer's submap carried, of the pose ``T_odom_peer_j`` in the peer's odometry frame."""
        self.inputs.append(("peer_gnss", peer, T_odom_peer_j, gnss))
        self._peer_index(peer)
        self._gnss_peer.setdefault(peer, []).append((np.asarray(T_odom_peer_j, float)[:3, 3].copy(), gnss))
        graph, values, stamps = gtsam.NonlinearFactorGraph(), gtsam.Values(), {}
        slots = self._tie_gnss(graph, values, stamps)
        if graph.size():
            self._gnss_step(graph, values, stamps, slots)

    def enu_transform(self) -> np.ndarray | None:
        """``T_own_enu``: the team's ENU frame in our odometry frame, or None before GNSS placed it."""
        return self._values().atPose3(E_KEY).matrix() if E_KEY in self._frames else None

    def _gnss_step(self, graph, values, stamps, slots: list[tuple]) -> None:
        """One step; ``slots`` are the (peer, position in ``graph``, position in the peer's frame, fix) of
        new peer-fix factors. Once a peer has
        more than ``gnss_peer_fixes_kept`` fix factors, all but the newest half (and the previous summary)
        are folded into one linear factor in the same step."""
        keep, remove, summaries = self.params.gnss_peer_fixes_kept, [], {}
        for peer in {slot[0] for slot in slots}:
            kept = self._peer_fix_factors.setdefault(peer, deque())
            if keep and len(kept) + sum(slot[0] == peer for slot in slots) > keep and len(kept) > keep // 2:
                folded = self._peer_fix_folded.setdefault(peer, [])
                for _ in range(len(kept) - keep // 2):
                    i, p, obs = kept.popleft()
                    remove.append(i)
                    folded.append((p, obs))
                if peer in self._peer_fix_summary:
                    remove.append(self._peer_fix_summary.pop(peer))
                summaries[peer] = graph.size()
                graph.add(self._fold(peer, folded))
        idx = self._step(graph, values, stamps, remove)
        for peer, pos, p, obs in slots:
            self._peer_fix_factors[peer].append((idx[pos], p, obs))
        for peer, pos in summaries.items():
            self._peer_fix_summary[peer] = idx[pos]

    def _fold(self, peer: str, fixes: list[tuple[np.ndarray, GnssObs]]) -> gtsam.LinearContainerFactor:
        """One linear factor on ``(t_p, e)``: the fix factors of ``fixes`` linearised at the current estimate."""
        est, t_key = self._values(), self._peer_index(peer)
        T_own_enu, gfg = est.atPose3(E_KEY).matrix(), gtsam.GaussianFactorGraph()
        for p, obs in fixes:
            gfg.push_back(self._peer_fix_factor(t_key, p, obs, T_own_enu).linearize(est))
        point = gtsam.Values()
        for key in (t_key,) if not self.params.gnss_peer_fixes_move_enu else (t_key, E_KEY):
            point.insert(key, est.atPose3(key))
        return gtsam.LinearContainerFactor(gtsam.HessianFactor(gfg), point)

    def _tie_gnss(self, graph, values, stamps) -> list[tuple]:
        """Add the GNSS factors that can be added: our fixes once ``e`` is placed, a peer's once ``e`` and
        its frame are. A frame is placed by a 4-DoF fit once its fixes spread over ``gnss_min_spread_m``.
        Returns the (peer, position in ``graph``, position in the peer's frame, fix) of the peer-fix factors
        added."""
        P, slots = self.params, []
        if E_KEY not in self._frames:
            if not self._gnss_own or self.latest < 0:
                return slots
            g = np.array([o.p_enu for _, o in self._gnss_own])
            if spread_m(g) < P.gnss_min_spread_m:
                return slots
            p = np.array([self.estimate[k][:3, 3] for k, _ in self._gnss_own])
            self._place_frame(E_KEY, inv(align_xyz_yaw(p, g)), graph, values)  # T_enu_own fitted
        for k, obs in self._gnss_own:
            graph.add(gnss_factor(self._own_key(k, graph, values, stamps), np.zeros(3), obs, P.gnss_huber_k))
        self._gnss_own.clear()
        T_own_enu = (values if values.exists(E_KEY) else self._values()).atPose3(E_KEY).matrix()
        for peer, fixes in self._gnss_peer.items():
            t_key = self._peer_index(peer)
            if not fixes:
                continue
            if t_key not in self._frames:
                g = np.array([o.p_enu for _, o in fixes])
                if spread_m(g) < P.gnss_min_spread_m:
                    continue
                self._place_frame(t_key, T_own_enu @ align_xyz_yaw(np.array([p for p, _ in fixes]), g), graph, values)
            for p, obs in fixes:
                slots.append((peer, graph.size(), p, obs))
                graph.add(self._peer_fix_factor(t_key, p, obs, T_own_enu))
            fixes.clear()
        return slots

    def _peer_fix_factor(self, t_key: int, p: np.ndarray, obs: GnssObs, T_own_enu: np.ndarray):
        """A peer's fix on ``(t_p, e)``, or, without ``gnss_peer_fixes_move_enu``, on ``t_p`` alone with ``e``
        held at its current estimate (then only our own fixes move ``e``)."""
        held = None if self.params.gnss_peer_fixes_move_enu else T_own_enu
        return gnss_factor(t_key, p, obs, self.params.gnss_huber_k, held)

    def _place_frame(self, key: int, T_own_frame: np.ndarray, graph, values) -> None:
        values.insert(key, gtsam.Pose3(T_own_frame))
        graph.add(gtsam.PriorFactorPose3(key, gtsam.Pose3(T_own_frame), self.GNSS_FRAME))
        self._frames.add(key)
