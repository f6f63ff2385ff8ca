"""Both robots' trajectories in the shared frame (the reference robot's odometry frame) against ground
truth after one common SE(3) alignment: ``ate_joint_rmse_m`` shows whether the robots' maps agree.

The same is computed for odometry alone placed with the back end's final frame transform, so the
sliding window's own contribution is visible next to it.
"""

from __future__ import annotations

import numpy as np

from dslam.eval.metrics import align_se3
from dslam.geometry import inv


def _rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a[:, :3, 3] - b[:, :3, 3]) ** 2, axis=1))))


def shared_frame_tracks(team) -> tuple[dict, dict, dict]:
    """(estimates, odometry, ground truth) per robot in the reference frame, for robots that have one."""
    views = {v.spec.name: v for v in team.views}
    ref = team.robots[0].reference
    if ref not in views or views[ref].T_world_start is None:
        return {}, {}, {}
    T_ref_world = inv(views[ref].T_world_start)
    est, odo, gt = {}, {}, {}
    for robot in team.robots:
        T = robot.T_reference_own()
        if T is None or views[robot.name].gt_world is None:
            continue
        est[robot.name] = T[None] @ robot.corrected_poses()
        odo[robot.name] = T[None] @ robot.poses
        gt[robot.name] = T_ref_world[None] @ views[robot.name].gt_world
    return est, odo, gt


def joint_rmse(tracks: dict[str, np.ndarray], gt: dict[str, np.ndarray]) -> dict[str, float]:
    """Per robot ATE RMSE (m) after one common SE(3) alignment of all ``tracks`` (shared frame) to ``gt``."""
    names = sorted(tracks)
    A = align_se3(np.concatenate([tracks[n] for n in names]), np.concatenate([gt[n] for n in names]))
    return {n: _rmse(A[None] @ tracks[n], gt[n]) for n in names}


def joint_ate(team) -> dict:
    est, odo, gt = shared_frame_tracks(team)
    out = {"reference": team.robots[0].reference, "robots_in_shared_frame": sorted(est)}
    if not est:
        return out
    for label, tracks in (("backend", est), ("odometry", odo)):
        out[label] = joint_rmse(tracks, gt)
    return out
