"""Trajectory metrics through evo: ATE after SE(3) alignment and KITTI-style relative errors.

``rpe_trans_percent`` follows the KITTI odometry benchmark: relative translation error over path
segments of 100 m to 800 m (by ground-truth path length, every start frame), divided by the segment
length and averaged. Trajectories shorter than 100 m use segments of a quarter and a half of their length,
and the lengths used are reported.
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass, field

import numpy as np
from evo.core import filters, metrics
from evo.core.geometry import GeometryException
from evo.core.metrics import PoseRelation, Unit
from evo.core.trajectory import PoseTrajectory3D

from dslam.core.geometry import path_length

log = logging.getLogger(__name__)


@dataclass
class TrajectoryMetrics:
    frames: int
    length_m: float
    ate_rmse_m: float
    ate_mean_m: float
    ate_median_m: float
    ate_max_m: float
    rpe_trans_percent: float
    rpe_rot_deg_per_100m: float
    rpe_segments_m: list[float] = field(default_factory=list)
    T_gt_est: list[list[float]] = field(default_factory=list)  # the SE(3) alignment applied for ATE

    def as_dict(self) -> dict:
        return asdict(self)


def to_evo(poses: np.ndarray, times: np.ndarray) -> PoseTrajectory3D:
    return PoseTrajectory3D(poses_se3=[np.asarray(p, float) for p in poses],
                            timestamps=np.asarray(times, float))


def align_se3(est: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """``T_gt_est`` that best aligns the estimate's positions onto the ground truth (Umeyama, no scale).

    Positions on a line (or a point) leave the rotation about it undetermined; the alignment then falls
    back to matching the first poses, with a warning.
    """
    times = np.arange(len(est), dtype=float)
    traj = to_evo(est, times)
    try:
        r, t, _ = traj.align(to_evo(gt, times), correct_scale=False)
    except GeometryException:
        log.warning("trajectory is degenerate for Umeyama alignment (straight line?): aligning first poses")
        return gt[0] @ np.linalg.inv(est[0])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = r, t
    return T


def _segment_lengths(length_m: float, wanted: list[float]) -> list[float]:
    fits = [L for L in wanted if L < length_m]
    if fits:
        return fits
    return [round(length_m / 4, 1), round(length_m / 2, 1)] if length_m > 2.0 else []


def relative_errors(est: np.ndarray, gt: np.ndarray, lengths: list[float]) -> tuple[float, float]:
    """KITTI-style (translation %, rotation deg/100 m) averaged over all segments of the given lengths."""
    times = np.arange(len(est), dtype=float)
    t_err, r_err = [], []
    for L in lengths:
        for relation, sink in ((PoseRelation.translation_part, t_err),
                               (PoseRelation.rotation_angle_deg, r_err)):
            rpe = metrics.RPE(pose_relation=relation, delta=L, delta_unit=Unit.meters, rel_delta_tol=0.05,
                              all_pairs=True, pairs_from_reference=True)
            try:
                rpe.process_data((to_evo(gt, times), to_evo(est, times)))
            except (metrics.MetricsException, filters.FilterException) as e:  # no pair of that length
                log.debug("no RPE pairs for %.0f m: %s", L, e)
                continue
            sink.append(np.asarray(rpe.error) / L)
    if not t_err:
        return float("nan"), float("nan")
    return float(np.mean(np.concatenate(t_err)) * 100.0), float(np.mean(np.concatenate(r_err)) * 100.0)


def horizontal_relative_error(est: np.ndarray, gt: np.ndarray, lengths: list[float]) -> float:
    """The translation part of :func:`relative_errors` (%) with each segment's error vector cut to its
    x and y in the segment's starting frame (the LiDAR's, so "height" is the sensor's z there, which
    leans with the road): the drift without its height part. The same segments as evo's RPE there (its
    pairs by path length, 5 % tolerance, every start frame) and the same error norm: evo's
    ``inv(T_i_j gt) T_i_j est`` has the length of ``t_i_j est - t_i_j gt``, which is in frame i. NaN
    without a segment."""
    errs = []
    for L in lengths:
        pairs = filters.filter_pairs_by_path(list(gt), L, 0.05 * L, all_pairs=True)
        if not pairs:
            continue
        i, j = np.array(pairs).T
        t_est = (np.linalg.inv(est[i]) @ est[j])[:, :3, 3]
        t_gt = (np.linalg.inv(gt[i]) @ gt[j])[:, :3, 3]
        errs.append(np.linalg.norm((t_est - t_gt)[:, :2], axis=1) / L)
    return float(np.mean(np.concatenate(errs)) * 100.0) if errs else float("nan")


def evaluate_trajectory(
    est: np.ndarray, gt: np.ndarray, segments_m: list[float] | None = None
) -> TrajectoryMetrics:
    """Metrics of estimated poses (N, 4, 4) against ground truth (N, 4, 4) of the same frames."""
    if len(est) != len(gt) or len(est) < 2:
        raise ValueError(f"need two equally long trajectories of 2+ poses, got {len(est)} and {len(gt)}")
    T_gt_est = align_se3(est, gt)
    aligned = T_gt_est[None] @ est
    err = np.linalg.norm(aligned[:, :3, 3] - gt[:, :3, 3], axis=1)
    length = float(path_length(gt[:, :3, 3])[-1])
    lengths = _segment_lengths(length, segments_m or [100.0 * k for k in range(1, 9)])
    rpe_t, rpe_r = relative_errors(est, gt, lengths) if lengths else (float("nan"), float("nan"))
    return TrajectoryMetrics(
        frames=len(est),
        length_m=length,
        ate_rmse_m=float(np.sqrt(np.mean(err**2))),
        ate_mean_m=float(err.mean()),
        ate_median_m=float(np.median(err)),
        ate_max_m=float(err.max()),
        rpe_trans_percent=rpe_t,
        rpe_rot_deg_per_100m=rpe_r,
        rpe_segments_m=lengths,
        T_gt_est=T_gt_est.tolist(),
    )
