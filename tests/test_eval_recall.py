"""dslam.eval.recall: the PCM outlier-injection test, own loops drawn and gated as the detector meets them."""

from types import SimpleNamespace

import numpy as np

from dslam.core.geometry import inv
from dslam.eval.recall import _own_pair_drawer, _path_travel, pcm_outlier_test
from dslam.loops.pcm import LoopHypothesis, PcmParams
from tests.helpers import straight_trajectory


def _one_robot_run(n: int = 26, step_m: float = 4.0):
    """A robot on a straight 100 m path with perfect odometry and true own loops between keyframes 20 m
    or more apart."""
    T = straight_trajectory(n, step_m)
    poses = {k: T[k] for k in range(n)}
    true = [LoopHypothesis(i, j, inv(T[i]) @ T[j], T[i], T[j]) for i in range(0, n - 5, 3) for j in (i + 5,)]
    loops = SimpleNamespace(pcm_loops={"r0": true}, own_poses=poses, peer_poses={})
    robot = SimpleNamespace(name="r0", loops=loops, keyframes=SimpleNamespace(ids=list(range(n)),
                                                                             frame_index=list(range(n))))
    return SimpleNamespace(robots={"r0": robot}, truth={"r0": SimpleNamespace(gt_world=T)}), true


def test_own_pairs_are_older_newer_and_far_enough_along_the_path():
    run, _ = _one_robot_run()
    travel = _path_travel(run.robots["r0"].loops.own_poses)
    assert travel[0] == 0.0 and np.isclose(travel[25], 100.0)
    draw, rng = _own_pair_drawer(travel, 20.0), np.random.default_rng(0)
    pairs = {draw(rng) for _ in range(2000)}
    assert all(i < j and travel[j] - travel[i] >= 20.0 for i, j in pairs)
    assert (0, 5) in pairs and (0, 25) in pairs and (20, 25) in pairs  # the nearest and farthest pairs too
    assert _own_pair_drawer(travel, 150.0) is None


def test_wrong_own_loops_meet_the_detector_s_odometry_gate_before_pcm():
    run, true = _one_robot_run()
    out = pcm_outlier_test(run, PcmParams(), ratio=0.5, intra_min_travel_m=20.0)["intra"]
    # metres off over at most 100 m of exact odometry: the gate (1 % a metre) stops every one
    assert out["injected"] == round(0.5 * len(true)) > 0
    assert out["stopped_by_odometry"] == out["injected"] and out["outliers_accepted"] == 0
    assert out["true_loops"] == len(true) and out["true_kept_share"] == 1.0
    # a loose gate (any drift) lets them through to PCM: the gate is what stopped them above
    loose = pcm_outlier_test(run, PcmParams(drift_per_m=1.0, drift_rad_per_m=1.0), ratio=0.5,
                             intra_min_travel_m=20.0)["intra"]
    assert loose["injected"] == out["injected"] and loose["stopped_by_odometry"] < loose["injected"]
    # without a far enough pair nothing is injected
    assert pcm_outlier_test(run, PcmParams(), ratio=0.5, intra_min_travel_m=500.0)["intra"]["injected"] == 0


def test_each_accepted_outlier_is_described_with_its_error_and_its_path_to_the_true_loops():
    run, true = _one_robot_run()
    # PCM that tolerates anything: every wrong loop that reaches it joins the clique
    loose = PcmParams(drift_per_m=10.0, drift_rad_per_m=10.0, loop_sigma_m=100.0, loop_sigma_rad=10.0)
    out = pcm_outlier_test(run, loose, ratio=0.5, intra_min_travel_m=20.0)["intra"]
    got = out["accepted_outliers"]
    assert out["outliers_accepted"] == len(got) == out["injected"] > 0
    travel = _path_travel(run.robots["r0"].loops.own_poses)
    for o in got:
        assert o["robot"] == o["peer"] == "r0" and o["own_kf"] < o["peer_kf"]
        assert o["off_m"] >= 3 * 2 ** 0.5 - 1e-9  # 3-20 m off in each of x and y
        nearest = min(abs(travel[o["own_kf"]] - travel[t.i]) + abs(travel[o["peer_kf"]] - travel[t.j])
                      for t in true)
        assert np.isclose(o["path_to_nearest_true_m"], nearest)
    # the run's own PCM lets none in, and describes none
    strict = pcm_outlier_test(run, PcmParams(), ratio=0.5, intra_min_travel_m=20.0)["intra"]
    assert strict["accepted_outliers"] == [] and strict["outliers_accepted"] == 0


def test_an_outlier_between_robots_is_placed_by_the_peer_s_path_and_by_its_cycle():
    from dslam.core.geometry import se2_to_T
    from dslam.eval.recall import _described

    A = {k: se2_to_T(10.0 * k, 0.0, 0.0) for k in range(10)}  # own keyframes 10 m apart
    B = {k: se2_to_T(0.0, 3.0 * k, 0.0) for k in range(10)}  # the peer's 3 m apart, in the same frame
    true = [LoopHypothesis(i, j, inv(A[i]) @ B[j], A[i], B[j]) for i, j in ((1, 2), (8, 8))]
    wrong = LoopHypothesis(3, 7, inv(A[3]) @ B[7] @ se2_to_T(5.0, 0.0, 0.0), A[3], B[7])
    travel = (_path_travel(A), _path_travel(B))
    o = _described(wrong, "a", "b", true, A, B, *travel)
    assert np.isclose(o["off_m"], 5.0) and o["own_kf"] == 3 and o["peer_kf"] == 7
    # to loop (1, 2): 20 m + 15 m of path; to (8, 8): 50 m + 3 m; the nearest is (1, 2)
    assert np.isclose(o["path_to_nearest_true_m"], 35.0)
    # the cycle's distance is the displacement on both robots: the same here, the paths being straight
    assert np.isclose(o["cycle_to_nearest_true_m"], 35.0)
    assert _described(wrong, "a", "b", [], A, B, *travel)["path_to_nearest_true_m"] is None
