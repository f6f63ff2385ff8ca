import numpy as np

from dslam.core.geometry import inv, se2_to_T
from dslam.loops.pcm import LoopHypothesis, Pcm, PcmParams, _max_clique


def _world():
    """Robot A drives along x, robot B back along x 3 m to the left; B's odometry frame is rotated."""
    A = [se2_to_T(4.0 * k, 0.0, 0.0) for k in range(30)]
    B = [se2_to_T(120.0 - 4.0 * k, 3.0, np.pi) for k in range(30)]
    T_A_B = se2_to_T(10.0, -20.0, 1.0)  # unknown to the robots: B's odometry frame in A's
    B_odom = [inv(T_A_B) @ b for b in B]
    return A, B, B_odom


def _true_loop(A, B, B_odom, i, j, noise=0.0, rng=None):
    T = inv(A[i]) @ B[j]
    if noise:
        T = T @ se2_to_T(*rng.normal(0, noise, 2), rng.normal(0, noise / 20))
    return LoopHypothesis(i, j, T, A[i], B_odom[j])


def test_consistent_loops_form_the_clique_and_outliers_are_dropped():
    rng = np.random.default_rng(0)
    A, B, Bo = _world()
    pcm = Pcm(PcmParams())
    true = [(i, 29 - i) for i in range(0, 30, 2)]
    for n, (i, j) in enumerate(true):
        pcm.add(_true_loop(A, B, Bo, i, j, 0.1, rng))
        if n % 3 == 0:  # an outlier: a plausible-looking but wrong transform
            k = int(rng.integers(30))
            pcm.add(LoopHypothesis(k, int(rng.integers(30)),
                                   se2_to_T(*rng.uniform(-20, 20, 2), rng.uniform(-3, 3)),
                                   A[k], Bo[int(rng.integers(30))]))
    accepted = {(loop.i, loop.j) for loop in pcm.accepted_loops()}
    assert accepted == set(true)


def test_single_loop_is_not_accepted_alone_and_consistency_is_zero_for_exact_loops():
    A, B, Bo = _world()
    pcm = Pcm(PcmParams(min_clique=2))
    assert pcm.add(_true_loop(A, B, Bo, 0, 29)) is False
    assert pcm.add(_true_loop(A, B, Bo, 10, 19)) is True
    assert pcm.consistency(pcm.loops[0], pcm.loops[1]) < 1e-9


def test_maximum_clique_is_exact():
    rng = np.random.default_rng(3)
    n = 25
    adj = [set() for _ in range(n)]
    for a in range(n):
        for b in range(a + 1, n):
            if rng.random() < 0.5:
                adj[a].add(b)
                adj[b].add(a)
    batch = _max_clique(adj, set(range(n)))
    assert all(v in adj[u] for u in batch for v in batch if u != v)
    # brute-force check on a small subgraph
    sub = set(range(12))
    best = max((c for c in _all_cliques(adj, sorted(sub))), key=len)
    assert len(_max_clique(adj, sub)) == len(best)


def _all_cliques(adj, nodes):
    from itertools import combinations

    for r in range(len(nodes), 0, -1):
        for c in combinations(nodes, r):
            if all(b in adj[a] for a, b in combinations(c, 2)):
                yield set(c)


def test_incremental_acceptance_equals_the_batch_maximum_clique():
    rng = np.random.default_rng(5)
    A, B, Bo = _world()
    pcm = Pcm(PcmParams())
    for _ in range(40):
        i, j = int(rng.integers(30)), int(rng.integers(30))
        if rng.random() < 0.6:
            pcm.add(_true_loop(A, B, Bo, i, j, 0.2, rng))
        else:
            pcm.add(LoopHypothesis(i, j, se2_to_T(*rng.uniform(-30, 30, 2), rng.uniform(-3, 3)), A[i], Bo[j]))
    assert len(pcm.accepted) == len(_max_clique(pcm.adjacency, set(range(len(pcm.loops)))))


def _lap():
    """One robot on a 63-keyframe lap (4 m apart) of a circle and on into a second; odometry drifts in yaw."""
    from tests.helpers import circle_keyframes, drifting

    truth = circle_keyframes(90)
    return truth, drifting(truth, 0.0005)


def test_own_loops_agree_with_odometry_within_the_drift_over_their_path_and_a_wrong_one_does_not():
    truth, odo = _lap()
    pcm = Pcm(PcmParams())
    true = LoopHypothesis(5, 68, inv(truth[5]) @ truth[68], odo[5], odo[68])
    assert pcm.agrees_with_odometry(true, travel_m=63 * 4.0)
    assert not pcm.agrees_with_odometry(true, travel_m=0.0)  # without travel, the drift is too large
    wrong = LoopHypothesis(5, 68, true.T_own_peer @ se2_to_T(8.0, -6.0, 0.5), odo[5], odo[68])
    assert not pcm.agrees_with_odometry(wrong, travel_m=63 * 4.0)


def test_a_wrong_own_loop_that_passes_the_odometry_check_is_left_out_of_the_clique():
    truth, odo = _lap()
    pcm = Pcm(PcmParams(drift_per_m=0.01))  # a gate loose enough to let the wrong loop below through
    for j in range(66, 90, 2):
        pcm.add(LoopHypothesis(j - 63, j, inv(truth[j - 63]) @ truth[j], odo[j - 63], odo[j]))
    # the next keyframe's place, 4 m along the street: plausible against a lap of drift, not against the
    # other loops
    wrong = LoopHypothesis(10, 75, inv(truth[11]) @ truth[75], odo[10], odo[75])
    assert pcm.agrees_with_odometry(wrong, travel_m=65 * 4.0)
    pcm.add(wrong)
    accepted = {(loop.i, loop.j) for loop in pcm.accepted_loops()}
    assert accepted == {(j - 63, j) for j in range(66, 90, 2)}


def test_the_default_drift_keeps_out_a_wrong_loop_that_one_percent_a_metre_lets_in():
    """True loops where A and B pass each other near A's start; a wrong loop 8 m off 136-160 m further on
    each robot. 1 % a metre over the 272-320 m of odometry in its cycles allows it (a sigma of 2.7 m or
    more); the default, KISS-ICP's drift on real KITTI-08 per axis, does not."""
    A = [se2_to_T(4.0 * k, 0.0, 0.0) for k in range(60)]
    B = [se2_to_T(240.0 - 4.0 * k, 3.0, np.pi) for k in range(60)]
    T_A_B = se2_to_T(10.0, -20.0, 1.0)
    Bo = [inv(T_A_B) @ b for b in B]
    true = [LoopHypothesis(i, 59 - i, inv(A[i]) @ B[59 - i], A[i], Bo[59 - i]) for i in range(0, 8, 2)]
    wrong = LoopHypothesis(40, 19, inv(A[40]) @ B[19] @ se2_to_T(8.0, 0.0, 0.0), A[40], Bo[19])
    for params, let_in in ((PcmParams(drift_per_m=0.01), True), (PcmParams(), False)):
        pcm = Pcm(params)
        for loop in true + [wrong]:
            pcm.add(loop)
        assert (wrong in pcm.accepted_loops()) is let_in
        assert all(loop in pcm.accepted_loops() for loop in true)
