"""Pairwise consistency maximisation (Mangelson et al. 2018) for loops between two robots, or along one
robot's path (then both "robots" are the robot itself, and each loop must also agree with its odometry).

Two loops a: T_Ai_Bj and b: T_Ak_Bl are consistent when the cycle they close with both robots'
odometry is near the identity: E = inv(T_Ai_Ak T_Ak_Bl) T_Ai_Bj T_Bj_Bl, with its SE(2) error
e = (x, y, yaw) tested as e^T S^-1 e < chi2(3, confidence). S adds both loops' covariances and the
odometry drift over the distances the cycle travels (a share of the distance in translation and in yaw).
The accepted set is the maximum clique of the consistency graph, kept incrementally: a new loop either
extends the current clique or the maximum clique is searched among its neighbours only, since any larger
clique must contain it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.stats import chi2

from dslam.core.geometry import inv
from dslam.loops.se2 import to_xyyaw, wrap


class PcmParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    confidence: float = Field(0.99, gt=0, lt=1)
    loop_sigma_m: float = Field(0.3, gt=0)
    loop_sigma_rad: float = Field(0.02, gt=0)
    # Standard deviations a metre, in each of x and y and in yaw, of the distance a cycle covers (the
    # keyframes' displacement on both robots, added) or, for the own-loop gate, of the path travelled.
    # 0.5 %: KISS-ICP's drift on the real KITTI-08 scans (0.82 % mean translational error in 3D over
    # 100-800 m, published), per axis (the mean norm of an isotropic 3D Gaussian is 1.6 sigma). That
    # errs loose twice: (k (d1 + d2))^2 exceeds two robots' independent k^2 (d1^2 + d2^2), and KITTI's
    # figure holds the position error heading error causes, which the yaw term counts again. The cycles
    # of true loops between robots on simulated KITTI-08 under `realism: kitti` fit 0.14 % and 2.1e-5
    # rad a metre (experiments/pcm_draws.py, docs/loops.md).
    drift_per_m: float = Field(0.005, ge=0, description="odometry drift per metre in x and in y")
    drift_rad_per_m: float = Field(0.0003, ge=0, description="odometry yaw drift per metre")
    min_clique: int = Field(2, ge=1, description="loops are accepted once this many agree")


@dataclass
class LoopHypothesis:
    """A loop between own keyframe ``i`` and peer keyframe ``j``: ``T_own_peer`` maps peer to own frame.
    For an own loop, ``j`` is the robot's own later keyframe and ``T_odom_peer`` its odometry pose."""

    i: int
    j: int
    T_own_peer: np.ndarray
    T_odom_own: np.ndarray  # own keyframe pose in own odometry frame
    T_odom_peer: np.ndarray  # peer keyframe pose in the peer's odometry frame (from its message)


@dataclass
class Pcm:
    params: PcmParams = field(default_factory=PcmParams)
    loops: list[LoopHypothesis] = field(default_factory=list)
    adjacency: list[set[int]] = field(default_factory=list)
    accepted: set[int] = field(default_factory=set)

    @property
    def threshold(self) -> float:
        return float(chi2.ppf(self.params.confidence, df=3))

    def consistency(self, a: LoopHypothesis, b: LoopHypothesis) -> float:
        """Squared Mahalanobis distance of the cycle error of loops ``a`` and ``b``."""
        e, dist = cycle_error(a, b)
        p = self.params
        var_t = 2 * p.loop_sigma_m**2 + (p.drift_per_m * dist) ** 2
        var_r = 2 * p.loop_sigma_rad**2 + (p.drift_rad_per_m * dist) ** 2
        return float(e[0] ** 2 / var_t + e[1] ** 2 / var_t + e[2] ** 2 / var_r)

    def agrees_with_odometry(self, loop: LoopHypothesis, travel_m: float) -> bool:
        """An intra-robot loop (both keyframes the robot's own, ``T_odom_peer`` the later one's odometry pose)
        against the odometry between its keyframes, which may have drifted by ``drift_per_m`` and
        ``drift_rad_per_m`` over the ``travel_m`` metres of path between them."""
        e = to_xyyaw(inv(inv(loop.T_odom_own) @ loop.T_odom_peer) @ loop.T_own_peer)
        e[2] = wrap(e[2])
        p = self.params
        var_t = p.loop_sigma_m**2 + (p.drift_per_m * travel_m) ** 2
        var_r = p.loop_sigma_rad**2 + (p.drift_rad_per_m * travel_m) ** 2
        return float(e[0] ** 2 / var_t + e[1] ** 2 / var_t + e[2] ** 2 / var_r) < self.threshold

    def add(self, loop: LoopHypothesis) -> bool:
        """Add a loop; returns whether it is in the accepted set afterwards."""
        v = len(self.loops)
        thr = self.threshold
        nbrs = {u for u, other in enumerate(self.loops) if self.consistency(loop, other) < thr}
        self.loops.append(loop)
        self.adjacency.append(nbrs)
        for u in nbrs:
            self.adjacency[u].add(v)
        if self.accepted <= nbrs:
            candidate = self.accepted | {v}
        else:
            candidate = _max_clique(self.adjacency, nbrs) | {v}
        if len(candidate) > len(self.accepted):
            self.accepted = candidate
        return v in self.accepted_loops_ids()

    def accepted_loops_ids(self) -> set[int]:
        return self.accepted if len(self.accepted) >= self.params.min_clique else set()

    def accepted_loops(self) -> list[LoopHypothesis]:
        return [self.loops[i] for i in sorted(self.accepted_loops_ids())]


def cycle_error(a: LoopHypothesis, b: LoopHypothesis) -> tuple[np.ndarray, float]:
    """The SE(2) error (x, y in m, yaw in rad) of the cycle loops ``a`` and ``b`` close with both robots'
    odometry (module docstring), and the distance (m) the odometry covers in it: the displacement from
    ``a``'s keyframe to ``b``'s on each robot, added."""
    T_own = inv(a.T_odom_own) @ b.T_odom_own  # T_Ai_Ak
    T_peer = inv(a.T_odom_peer) @ b.T_odom_peer  # T_Bj_Bl
    e = to_xyyaw(inv(T_own @ b.T_own_peer) @ a.T_own_peer @ T_peer)
    e[2] = wrap(e[2])
    return e, float(np.linalg.norm(T_own[:3, 3]) + np.linalg.norm(T_peer[:3, 3]))


def _max_clique(adj: list[set[int]], candidates: set[int]) -> set[int]:
    """Maximum clique within ``candidates`` (Bron-Kerbosch with pivoting)."""
    best: set[int] = set()

    def expand(r: set[int], p: set[int], x: set[int]) -> None:
        nonlocal best
        if not p and not x:
            if len(r) > len(best):
                best = set(r)
            return
        if len(r) + len(p) <= len(best):
            return
        pivot = max(p | x, key=lambda u: len(adj[u] & p))
        for u in list(p - adj[pivot]):
            expand(r | {u}, p & adj[u], x & adj[u])
            p = p - {u}
            x = x | {u}

    expand(set(), set(candidates), set())
    return best
