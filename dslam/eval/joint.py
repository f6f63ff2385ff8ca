"""Both robots' trajectories in the shared frame (the reference robot's odometry frame) against ground
truth after one common SE(3) alignment: ``ate_joint_rmse_m`` shows whether the robots' maps agree.

The same is computed for odometry alone placed with the back end's final frame transform, so the
sliding window's own contribution is visible next to it.

One alignment serves all robots, so a change that places one robot better can move another's figure
either way: the alignment shifts towards the one that fits. ``team`` is the RMSE over every pose of every
robot in the shared frame with ground truth under that alignment, the figure the alignment minimises,
and so the one that compares runs.
"""

from __future__ import annotations

import numpy as np

from dslam.core.geometry import inv
from dslam.eval.metrics import align_se3
from dslam.results.records import Run


def shared_frame_tracks(run: Run) -> tuple[dict, dict, dict]:
    """(estimates, odometry, ground truth) per robot in the reference frame: the first two for every robot
    that joined the shared frame, ground truth for those of them whose truth is known, with the reference
    robot's (no truth is needed to place a robot: that is the robots' own work)."""
    truth, ref = run.truth, run.reference
    est, odo, gt = {}, {}, {}
    for r in run.robots.values():
        T = r.T_reference_own
        if T is None:
            continue
        est[r.name] = T[None] @ r.corrected
        # odometry into the frame the robot reports its poses in (anchored to ENU with comm.pose: settled)
        G = np.asarray(r.extra.get("T_shared_odom", np.eye(4)), float)
        odo[r.name] = (T @ G)[None] @ r.odometry
        if r.name in truth and ref in truth:
            gt[r.name] = inv(truth[ref].T_world_start)[None] @ truth[r.name].gt_world
    return est, odo, gt


def _squared_errors(tracks: dict[str, np.ndarray], gt: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per robot, the squared position error (m^2) of each pose after one common SE(3) alignment of all
    ``tracks`` (shared frame) to ``gt``."""
    names = sorted(tracks)
    A = align_se3(np.concatenate([tracks[n] for n in names]), np.concatenate([gt[n] for n in names]))
    return {n: np.sum(((A[None] @ tracks[n])[:, :3, 3] - gt[n][:, :3, 3]) ** 2, axis=1) for n in names}


def _per_robot(sq: dict[str, np.ndarray]) -> dict[str, float]:
    return {n: float(np.sqrt(np.mean(e))) for n, e in sq.items()}


def _pooled(sq: dict[str, np.ndarray]) -> float:
    return float(np.sqrt(np.mean(np.concatenate(list(sq.values())))))


def joint_rmse(tracks: dict[str, np.ndarray], gt: dict[str, np.ndarray]) -> dict[str, float]:
    """Per robot ATE RMSE (m) after one common SE(3) alignment of all ``tracks`` (shared frame) to ``gt``."""
    return _per_robot(_squared_errors(tracks, gt))


def team_rmse(tracks: dict[str, np.ndarray], gt: dict[str, np.ndarray]) -> float:
    """ATE RMSE (m) over all poses of all ``tracks`` after the one common alignment of :func:`joint_rmse`."""
    return _pooled(_squared_errors(tracks, gt))


def joint_ate(run: Run) -> dict:
    """``summary.json`` -> ``joint``: the robots in the shared frame, and the joint ATE of those with
    ground truth (``backend``, and ``odometry`` placed with the same frame transforms), per robot and over
    the whole team (``team``)."""
    est, odo, gt = shared_frame_tracks(run)
    out = {"reference": run.reference, "robots_in_shared_frame": sorted(est)}
    if not gt:
        return out
    out["team"] = {}
    for label, tracks in (("backend", est), ("odometry", odo)):
        sq = _squared_errors({n: tracks[n] for n in gt}, gt)
        out[label], out["team"][label] = _per_robot(sq), _pooled(sq)
    return out
