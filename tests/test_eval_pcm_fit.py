"""dslam.eval.pcm_fit: the cycles of pairs of true loops, and the drift a metre fitted to them."""

from types import SimpleNamespace

import numpy as np

from dslam.core.geometry import inv, se2_to_T
from dslam.eval.loops import true_loops
from dslam.eval.pcm_fit import Cycles, fit_drift, percentiles_by_distance, true_pair_cycles
from dslam.loops.pcm import LoopHypothesis


def _cycles(n: int, s0: float, k: float, s0_rad: float, k_rad: float, seed: int = 0) -> Cycles:
    rng = np.random.default_rng(seed)
    d = rng.uniform(0, 600, n)
    sd_t, sd_r = np.sqrt(s0**2 + (k * d) ** 2), np.sqrt(s0_rad**2 + (k_rad * d) ** 2)
    return Cycles(d, np.c_[rng.normal(0, 1, (n, 2)) * sd_t[:, None], rng.normal(0, 1, n) * sd_r])


def test_the_fit_recovers_the_noise_and_the_drift_a_metre_the_cycles_were_drawn_with():
    fit = fit_drift(_cycles(4000, 0.1, 0.002, 0.003, 3e-5))
    assert fit.pairs == 4000
    assert abs(fit.cycle_sigma_m - 0.1) < 0.015 and abs(fit.drift_per_m - 0.002) < 0.0001
    assert abs(fit.cycle_sigma_rad - 0.003) < 0.0005 and abs(fit.drift_rad_per_m - 3e-5) < 2e-6
    # twice the drift is seen as twice the drift
    assert abs(fit_drift(_cycles(4000, 0.1, 0.004, 0.003, 3e-5)).drift_per_m - 0.004) < 0.0002
    assert fit_drift(_cycles(9, 0.1, 0.002, 0.003, 3e-5)) is None
    # no drift at all is found as (about) none
    still = fit_drift(_cycles(4000, 0.1, 0.0, 0.003, 0.0))
    assert still.drift_per_m < 2e-4 and still.drift_rad_per_m < 3e-6  # a tenth of the drifts above
    assert abs(still.cycle_sigma_m - 0.1) < 0.01


def test_bands_count_every_pair_once_and_the_last_is_open():
    c = Cycles(np.array([10.0, 60.0, 70.0, 700.0, 1500.0]),
               np.array([[0.1, 0, 0], [0.3, 0.4, 0.01], [0.5, 0, 0], [1, 0, 0], [2, 0, 0]]))
    bands = percentiles_by_distance(c, edges_m=(0, 50, 200, np.inf), q=100)
    assert [b["pairs"] for b in bands] == [1, 2, 2] and bands[-1]["to_m"] is None
    assert np.isclose(bands[1]["trans_m"], 0.5) and np.isclose(bands[1]["yaw_deg"], np.rad2deg(0.01))


def _two_robot_run(yaw_drift_per_kf: float):
    """A drives along x, B back along x 3 m to the left with its odometry turning a little every keyframe;
    B's odometry frame is unknown to A. True loops where they pass each other, and one wrong loop."""
    n = 20
    A = [se2_to_T(4.0 * k, 0.0, 0.0) for k in range(n)]
    B = [se2_to_T(76.0 - 4.0 * k, 3.0, np.pi) for k in range(n)]
    B_odom, T = [], se2_to_T(5.0, 7.0, 0.4)
    for k in range(n):  # B's odometry: its true steps, each turned a little
        B_odom.append(T.copy())
        if k + 1 < n:
            T = T @ inv(B[k]) @ B[k + 1] @ se2_to_T(0, 0, yaw_drift_per_kf)
    loops = [LoopHypothesis(i, n - 1 - i, inv(A[i]) @ B[n - 1 - i], A[i], B_odom[n - 1 - i])
             for i in range(0, n, 4)]
    wrong = LoopHypothesis(2, 3, inv(A[2]) @ B[3] @ se2_to_T(6.0, 0, 0), A[2], B_odom[3])

    def robot(name, kfs):
        ids = list(range(n))
        return SimpleNamespace(name=name, keyframes=SimpleNamespace(ids=ids, frame_index=ids), loops=kfs)

    det = SimpleNamespace(pcm_loops={"b": loops + [wrong], "a": loops})
    # b holds the same loops seen from its side (a loop one robot verified enters both robots' sets)
    mirror = [LoopHypothesis(lp.j, lp.i, inv(lp.T_own_peer), B_odom[lp.j], A[lp.i]) for lp in loops]
    det_b = SimpleNamespace(pcm_loops={"a": mirror})
    run = SimpleNamespace(robots={"a": robot("a", det), "b": robot("b", det_b)},
                          truth={"a": SimpleNamespace(gt_world=np.array(A)),
                                 "b": SimpleNamespace(gt_world=np.array(B))})
    return run, loops, wrong


def test_cycles_come_from_the_true_loops_between_robots_only():
    run, loops, wrong = _two_robot_run(0.0)
    gt_a, gt_b = (dict(enumerate(run.truth[r].gt_world)) for r in "ab")
    assert true_loops(loops + [wrong], gt_a, gt_b) == loops
    c = true_pair_cycles(run)
    m = len(loops)
    # each pair once, though both robots hold it; the wrong loop and the robot's own list are left out
    assert len(c) == m * (m - 1) // 2
    assert np.allclose(c.error, 0, atol=1e-9)  # exact odometry closes every cycle
    assert np.isclose(c.dist_m.max(), 2 * 64.0)  # the farthest pair: 64 m on each robot


def test_drifting_odometry_opens_the_cycles_with_their_distance():
    run, loops, _ = _two_robot_run(0.002)
    c = true_pair_cycles(run)
    err = np.hypot(c.error[:, 0], c.error[:, 1])
    near, far = c.dist_m < 40, c.dist_m > 100
    assert err[far].min() > err[near].max() > 0
    assert np.all(np.abs(c.error[:, 2]) > 0)
