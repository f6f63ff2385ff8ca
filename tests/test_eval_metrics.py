import numpy as np
import pytest

from dslam.core.geometry import se2_to_T
from dslam.eval.metrics import align_se3, evaluate_trajectory
from tests.helpers import loop_trajectory, straight_trajectory


def test_perfect_estimate_has_zero_error():
    gt = straight_trajectory(300, 1.0)
    m = evaluate_trajectory(gt.copy(), gt)
    assert m.ate_rmse_m < 1e-9 and m.rpe_trans_percent < 1e-9
    assert m.rpe_segments_m == [100.0, 200.0]


def test_rigid_offset_is_aligned_away():
    gt = loop_trajectory(300, 40.0, laps=1.0)
    T = se2_to_T(10.0, -5.0, 0.4)
    est = T[None] @ gt
    m = evaluate_trajectory(est, gt)
    assert m.ate_rmse_m < 1e-6
    assert np.allclose(align_se3(est, gt) @ T, np.eye(4), atol=1e-6)


def test_scale_drift_shows_in_relative_error():
    gt = straight_trajectory(500, 1.0)
    est = gt.copy()
    est[:, 0, 3] *= 1.02  # 2 percent too long
    m = evaluate_trajectory(est, gt)
    assert m.rpe_trans_percent == pytest.approx(2.0, abs=0.05)
    assert m.ate_rmse_m > 1.0


def test_short_trajectories_use_shorter_segments():
    gt = straight_trajectory(41, 1.0)
    m = evaluate_trajectory(gt.copy(), gt)
    assert m.rpe_segments_m == [10.0, 20.0]
    with pytest.raises(ValueError):
        evaluate_trajectory(gt[:1], gt[:1])


def test_straight_line_falls_back_to_first_pose_alignment(caplog):
    gt = straight_trajectory(50, 1.0)
    T = se2_to_T(3.0, 1.0, 0.2)
    assert np.allclose(align_se3(T[None] @ gt, gt) @ T, np.eye(4), atol=1e-9)
    assert "degenerate" in caplog.text


def test_rpe_with_no_pair_of_a_segment_s_length_is_nan_not_an_error():
    from dslam.eval.metrics import relative_errors
    from tests.helpers import straight_trajectory

    gt = straight_trajectory(60, 0.05)  # 3 m of path: no pair 3.2 m apart
    t, r = relative_errors(gt, gt, [3.2])
    assert np.isnan(t) and np.isnan(r)


def _climbing(gt: np.ndarray, per_step_m: float) -> np.ndarray:
    """``gt`` with every step's translation raised by ``per_step_m`` (a height drift, in the pose frame)."""
    est = [gt[0]]
    for a, b in zip(gt[:-1], gt[1:]):
        step = np.linalg.inv(a) @ b
        step[2, 3] += per_step_m
        est.append(est[-1] @ step)
    return np.array(est)


def test_the_horizontal_drift_leaves_out_height_only():
    from dslam.eval.metrics import horizontal_relative_error, relative_errors

    gt = loop_trajectory(400, radius=40.0, laps=2.0)  # about 500 m
    lengths = [100.0, 200.0]
    climbing = _climbing(gt, 0.01)
    full, _ = relative_errors(climbing, gt, lengths)
    assert full == pytest.approx(0.01 / (2 * np.pi * 80 / 400) * 100, rel=0.05)  # 1 cm a 1.26 m step
    assert horizontal_relative_error(climbing, gt, lengths) == pytest.approx(0.0, abs=1e-9)
    stretched = gt.copy()
    stretched[:, :3, 3] *= 1.01  # a scale error, all of it horizontal
    assert horizontal_relative_error(stretched, gt, lengths) == pytest.approx(
        relative_errors(stretched, gt, lengths)[0], rel=1e-6)


def test_the_horizontal_drift_is_cut_in_the_segment_s_starting_frame():
    """A level road that tips onto a 30 degree ramp, and a drift straight up from the level road: every
    100 m segment starts on the level, so none of it is horizontal there, though the segments' ends lean."""
    from dslam.eval.metrics import horizontal_relative_error, relative_errors

    a = np.deg2rad(30.0)
    R = np.array([[np.cos(a), 0.0, -np.sin(a)], [0.0, 1.0, 0.0], [np.sin(a), 0.0, np.cos(a)]])  # nose up
    gt = np.repeat(np.eye(4)[None], 245, axis=0)  # 245 m: no 95-105 m segment starts on the ramp
    for k in range(245):
        s = max(k - 150, 0)
        gt[k, :3, 3] = [min(k, 150) + s * np.cos(a), 0.0, s * np.sin(a)]
        if k > 150:
            gt[k, :3, :3] = R
    est = gt.copy()
    est[:, 2, 3] += 0.01 * np.arange(245)  # 1 cm a metre, up in the level road's frame
    assert relative_errors(est, gt, [100.0])[0] == pytest.approx(1.0, rel=0.1)
    assert horizontal_relative_error(est, gt, [100.0]) == pytest.approx(0.0, abs=1e-9)
