"""PCM's noise model against measured residuals: the cycles that pairs of true loops close with the robots'
odometry (:func:`dslam.loops.pcm.cycle_error`), and the drift a metre that explains them.

PCM takes each cycle's error, per axis, as zero-mean Gaussian with variance ``s0^2 + (k d)^2``: ``s0`` the
two loops' noise together (``2 loop_sigma^2`` in :class:`~dslam.loops.pcm.PcmParams`), ``k`` the
odometry's drift a metre, ``d`` the distance the cycle covers (m, the keyframes' displacement on both
robots, added). :func:`fit_drift` finds ``s0`` and ``k`` by maximum likelihood, in x and y together and in
yaw apart, from :func:`true_pair_cycles` of a finished run. Pairs share loops, so they are not
independent: the fit is a measured scale to set the model beside, not a confidence interval.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from dslam.eval.loops import gt_kf_poses, true_loops
from dslam.loops.pcm import cycle_error
from dslam.results.records import Run

MIN_PAIRS = 10  # fewer cycles than this fit nothing


@dataclass(frozen=True)
class Cycles:
    """Cycle errors of pairs of true loops: ``dist_m`` (N,) the distance each covers, ``error`` (N, 3) its
    (x, y in m, yaw in rad)."""

    dist_m: np.ndarray
    error: np.ndarray

    def __len__(self) -> int:
        return len(self.dist_m)


@dataclass(frozen=True)
class DriftFit:
    """Per axis: ``cycle_sigma_m`` and ``cycle_sigma_rad``, the constant part (both loops' noise
    together), and ``drift_per_m`` and ``drift_rad_per_m``, the part a metre of the cycle's distance
    (0 when the cycles show none)."""

    pairs: int
    cycle_sigma_m: float
    drift_per_m: float
    cycle_sigma_rad: float
    drift_rad_per_m: float


def true_pair_cycles(run: Run, tp_trans_m: float = 1.5, tp_yaw_deg: float = 3.0) -> Cycles:
    """The cycle of every pair of true loops between two robots, each pair of robots once: from the PCM
    set of the robot first by name (a loop one robot verified enters both robots' sets). Own loops are
    left out: their odometry enters both sides of the cycle."""
    dist, err = [], []
    for robot in run.robots.values():
        det = robot.loops
        if det is None or robot.name not in run.truth:
            continue
        gt_own = gt_kf_poses(robot, run.truth[robot.name])
        for peer, loops in det.pcm_loops.items():
            if peer <= robot.name or peer not in run.truth:
                continue
            true = true_loops(loops, gt_own, gt_kf_poses(run.robots[peer], run.truth[peer]),
                              tp_trans_m, tp_yaw_deg)
            for a in range(len(true)):
                for b in range(a + 1, len(true)):
                    e, d = cycle_error(true[a], true[b])
                    err.append(e)
                    dist.append(d)
    return Cycles(np.asarray(dist, float), np.asarray(err, float).reshape(-1, 3))


def fit_drift(cycles: Cycles) -> DriftFit | None:
    """Maximum-likelihood ``s0`` and ``k`` (module docstring) for translation (x and y) and yaw; None with
    fewer than :data:`MIN_PAIRS` pairs or when the search does not converge."""
    if len(cycles) < MIN_PAIRS:
        return None
    d = cycles.dist_m

    def fit(components: np.ndarray, start: tuple[float, float]) -> tuple[float, float] | None:
        sq = (components**2).sum(1)
        n = components.shape[1]

        def nll(theta):  # log s0 (s0 > 0), and k itself: a drift of 0 is reachable
            var = np.exp(2 * theta[0]) + (theta[1] * d) ** 2
            return 0.5 * float(np.sum(sq / var + n * np.log(var)))

        res = minimize(nll, np.array([np.log(start[0]), start[1]]), method="Nelder-Mead",
                       options={"xatol": 1e-7, "fatol": 1e-7, "maxiter": 4000})
        return (float(np.exp(res.x[0])), abs(float(res.x[1]))) if res.success else None

    trans, yaw = fit(cycles.error[:, :2], (0.2, 0.003)), fit(cycles.error[:, 2:], (0.005, 3e-5))
    if trans is None or yaw is None:
        return None
    return DriftFit(len(cycles), trans[0], trans[1], yaw[0], yaw[1])


def percentiles_by_distance(cycles: Cycles, edges_m: tuple[float, ...] = (0, 50, 200, 500, 1000, np.inf),
                            q: float = 95.0) -> list[dict]:
    """Per band of the cycle's distance (``to_m`` None: no upper end): how many pairs, and the ``q``
    percentile of the translation error (m) and of the yaw error (deg)."""
    out = []
    t = np.hypot(cycles.error[:, 0], cycles.error[:, 1])
    yaw = np.rad2deg(np.abs(cycles.error[:, 2]))
    for lo, hi in zip(edges_m[:-1], edges_m[1:]):
        sel = (cycles.dist_m >= lo) & (cycles.dist_m < hi)
        if sel.any():
            out.append({"from_m": float(lo), "to_m": None if np.isinf(hi) else float(hi),
                        "pairs": int(sel.sum()), "trans_m": float(np.percentile(t[sel], q)),
                        "yaw_deg": float(np.percentile(yaw[sel], q))})
    return out
