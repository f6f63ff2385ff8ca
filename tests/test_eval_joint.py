import numpy as np
import pytest

from dslam.eval.joint import joint_rmse, team_rmse
from tests.helpers import drifting, loop_trajectory, straight_trajectory


def _robots():
    """Two robots' true poses in one frame, and estimates: r0 exact, r1 drifting in yaw."""
    gt = {"r0": loop_trajectory(120), "r1": straight_trajectory(80, 2.0, yaw=0.3)}
    est = {"r0": gt["r0"].copy(), "r1": np.array(drifting(list(gt["r1"]), 0.004))}
    return est, gt


def test_the_team_figure_pools_every_pose_under_the_one_alignment():
    est, gt = _robots()
    per_robot, team = joint_rmse(est, gt), team_rmse(est, gt)
    n = {k: len(v) for k, v in gt.items()}
    pooled = np.sqrt(sum(n[k] * per_robot[k] ** 2 for k in n) / sum(n.values()))
    assert team == pytest.approx(pooled, rel=1e-9)
    assert min(per_robot.values()) < team < max(per_robot.values())
    assert per_robot["r0"] > 0.01  # the exact robot pays for the alignment its drifting peer pulls
    assert team_rmse(gt, gt) == pytest.approx(0.0, abs=1e-9)


def test_the_team_figure_falls_when_a_robot_is_placed_better():
    """Moving r1 towards its truth can raise r0's own figure (the alignment no longer leans on r0 to
    fit r1), but the team's falls: the alignment minimises the pooled error."""
    est, gt = _robots()
    better = {"r0": est["r0"], "r1": np.array(drifting(list(gt["r1"]), 0.002))}
    assert team_rmse(better, gt) < team_rmse(est, gt)
