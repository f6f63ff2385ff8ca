import numpy as np
import pytest

from dslam.backend.global_graph import GlobalGraph, GlobalParams
from dslam.backend.gnss_factors import gnss_error
from dslam.backend.replay import replay
from dslam.backend.sliding_window import SlidingWindow, SlidingWindowParams
from dslam.core.geometry import inv, make_T, rot_z, se2_to_T
from dslam.core.gnss import GnssObs
from tests.helpers import drifting, two_robot_graph

T_ENU_OWN = se2_to_T(120.0, -45.0, 0.7, 3.0)  # our odometry frame in ENU (unknown to the robot)
SIGMA = np.array([0.03, 0.03, 0.06])


def _fix(T_own_pose, rng, outlier=0.0):
    p = (T_ENU_OWN @ T_own_pose)[:3, 3] + rng.normal(0, SIGMA) + outlier
    return GnssObs(p, SIGMA)


def _backends(**params):
    return [SlidingWindow(SlidingWindowParams(window_keyframes=10, **params)),
            GlobalGraph(GlobalParams(**params))]


def test_jacobians_match_numeric_differentiation():
    import gtsam

    rng = np.random.default_rng(0)
    T_F = make_T(rot_z(0.4) @ gtsam.Rot3.RzRyRx(0.1, -0.2, 0.0).matrix(), np.array([3.0, -1.0, 0.5]))
    T_e = make_T(rot_z(-1.1), np.array([-20.0, 4.0, 1.0]))
    p, g = rng.normal(size=3) * 5, rng.normal(size=3) * 50
    _, H_F, H_e = gnss_error(T_F, T_e, p, g, jacobians=True)
    eps = 1e-6
    for H, which in ((H_F, 0), (H_e, 1)):
        num = np.zeros((3, 6))
        for i in range(6):
            d = np.zeros(6)
            d[i] = eps
            args = [T_F, T_e]
            plus = [a.copy() for a in args]
            minus = [a.copy() for a in args]
            plus[which] = gtsam.Pose3(args[which]).retract(d).matrix()
            minus[which] = gtsam.Pose3(args[which]).retract(-d).matrix()
            num[:, i] = (gnss_error(*plus, p, g)[0] - gnss_error(*minus, p, g)[0]) / (2 * eps)
        assert np.allclose(H, num, atol=1e-5)


@pytest.mark.parametrize("backend", _backends() + _backends(gnss_peer_fixes_move_enu=False),
                         ids=["sliding_window", "global", "sliding_window_e_held", "global_e_held"])
def test_fixes_place_a_peer_frame_without_any_loop(backend):
    own, T_frames, peer_world, peer_odom = two_robot_graph()
    rng = np.random.default_rng(1)
    for k, T in enumerate(own):
        backend.add_keyframe(k, T, _fix(T, rng))
        backend.add_peer_gnss("r1", peer_odom[k], _fix(peer_world[k], rng))
    err = inv(T_frames) @ backend.frame_transform("r1")
    assert np.linalg.norm(err[:3, 3]) < 0.1 and abs(np.arctan2(err[1, 0], err[0, 0])) < 0.005
    assert np.allclose(inv(backend.enu_transform())[:3, 3], T_ENU_OWN[:3, 3], atol=0.1)


# a noise model that admits the injected drift (3 mrad a step)
@pytest.mark.parametrize("backend", _backends(odom_sigmas=[0.003] * 3 + [0.02] * 3),
                         ids=["sliding_window", "global"])
def test_fixes_correct_odometry_drift(backend):
    own, *_ = two_robot_graph()
    odo = drifting(own, 0.003)
    rng = np.random.default_rng(2)
    for k, T in enumerate(odo):
        backend.add_keyframe(k, T, _fix(own[k], rng))
    # in ENU, the frame the fixes are in (the own frame's heading is held by the first keyframe's prior
    # and the biased odometry rotations, so the own frame itself is not what the fixes correct)
    last = len(own) - 1
    odom_err = np.linalg.norm(odo[last][:3, 3] - own[last][:3, 3])
    T_enu_own = inv(backend.enu_transform())
    est_err = np.linalg.norm((T_enu_own @ backend.trajectory()[last])[:3, 3] - (T_ENU_OWN @ own[last])[:3, 3])
    assert odom_err > 4.0 and est_err < 0.1


def test_fixes_that_do_not_spread_place_no_frame():
    own, _, peer_world, peer_odom = two_robot_graph()
    sw, rng = SlidingWindow(), np.random.default_rng(3)
    for k in range(2):  # 4 m of travel, under the 10 m the fit needs
        sw.add_keyframe(k, own[k], _fix(own[k], rng))
        sw.add_peer_gnss("r1", peer_odom[k], _fix(peer_world[k], rng))
    assert sw.enu_transform() is None and sw.frame_transform("r1") is None
    sw.add_keyframe(2, own[2], _fix(own[2], rng))
    sw.add_keyframe(3, own[3], _fix(own[3], rng))
    assert sw.enu_transform() is not None and sw.frame_transform("r1") is None  # the peer's still 4 m


def test_an_outlier_fix_is_held_by_the_robust_kernel():
    own, *_ = two_robot_graph()
    rng = np.random.default_rng(4)
    g = GlobalGraph()
    for k, T in enumerate(own):
        g.add_keyframe(k, T, _fix(T, rng, outlier=np.array([30.0, 0, 0]) if k == 15 else 0.0))
    assert max(np.linalg.norm(g.trajectory()[k][:3, 3] - own[k][:3, 3]) for k in range(len(own))) < 0.3


def test_replay_carries_the_fixes():
    own, T_frames, peer_world, peer_odom = two_robot_graph()
    rng = np.random.default_rng(5)
    sw = SlidingWindow()
    for k, T in enumerate(own):
        sw.add_keyframe(k, T, _fix(T, rng))
        sw.add_peer_gnss("r1", peer_odom[k], _fix(peer_world[k], rng))
    g = replay(sw.inputs, GlobalGraph())
    err = inv(sw.frame_transform("r1")) @ g.frame_transform("r1")
    assert np.linalg.norm(err[:3, 3]) < 0.1  # 0.05 m measured: the two hold e at different estimates


def test_the_window_keeps_a_bounded_number_of_fixes():
    """Own fixes leave with their keyframes; a peer's fixes tie t_p and e, which stay, so past
    ``gnss_peer_fixes_kept`` the older ones are folded into one linear factor."""
    import gtsam

    own, T_frames, peer_world, peer_odom = two_robot_graph(n=60)
    rng, counts = np.random.default_rng(6), []
    sw = SlidingWindow(SlidingWindowParams(gnss_peer_fixes_kept=15))
    for k, T in enumerate(own):
        sw.add_keyframe(k, T, _fix(T, rng))
        sw.add_peer_gnss("r1", peer_odom[k], _fix(peer_world[k], rng))
        fg = sw.smoother.getFactors()
        counts.append(sum(isinstance(fg.at(i), gtsam.CustomFactor) for i in range(fg.size())))
    assert max(counts[30:]) <= 10 + 15 + 2 and min(counts[30:]) >= 10 + 7 - 2
    assert sw.gnss.folded_peers == ["r1"]
    err = inv(T_frames) @ sw.frame_transform("r1")
    assert np.linalg.norm(err[:3, 3]) < 0.1


@pytest.mark.parametrize("make", [
    lambda k: SlidingWindow(SlidingWindowParams(gnss_peer_fixes_kept=k, gnss_peer_fixes_move_enu=True)),
    lambda k: GlobalGraph(GlobalParams(gnss_peer_fixes_kept=k, gnss_peer_fixes_move_enu=True)),
    lambda k: GlobalGraph(GlobalParams(gnss_peer_fixes_kept=k, solver="lm", gnss_peer_fixes_move_enu=True))],
                         ids=["sliding_window", "global_isam2", "global_lm"])
def test_folding_old_peer_fixes_keeps_their_information(make):
    """With a peer's fixes on (t_p, e), folding is a re-linearisation of the same factors. (With e held,
    the option, a fold also conditions the folded fixes on the current e, so it is not the same problem.)"""
    own, T_frames, peer_world, peer_odom = two_robot_graph(n=40)
    out = []
    for keep in (0, 8):
        b, rng = make(keep), np.random.default_rng(8)
        for k, T in enumerate(own):
            b.add_keyframe(k, T, _fix(T, rng))
            b.add_peer_gnss("r1", peer_odom[k], _fix(peer_world[k], rng))
        out.append(b.frame_transform("r1"))
    d = inv(out[0]) @ out[1]
    # dropping them instead: 0.028 m
    assert np.linalg.norm(d[:3, 3]) < 0.015 and abs(np.arctan2(d[1, 0], d[0, 0])) < 5e-4


def test_loops_own_and_peer_fixes_together_in_the_window():
    """The combination that broke gtsam's smoother when peer fixes sat on marginalised peer keyframes."""
    own, T_frames, peer_world, peer_odom = two_robot_graph(n=40)
    rng, sw = np.random.default_rng(7), SlidingWindow()
    for k, T in enumerate(own):
        sw.add_keyframe(k, T, _fix(T, rng))
        j = len(own) - 1 - k
        sw.add_peer_gnss("r1", peer_odom[j], _fix(peer_world[j], rng))
        for i in (k, max(0, k - 12)):  # one loop inside the window, one to a keyframe that left it
            sw.add_loop("r1", i, peer_odom[len(own) - 1 - i], inv(own[i]) @ peer_world[len(own) - 1 - i])
    err = inv(T_frames) @ sw.frame_transform("r1")
    assert np.linalg.norm(err[:3, 3]) < 0.1


def _enu_error(T_enu_pose, T_own_true) -> float:
    return float(np.linalg.norm(T_enu_pose[:3, 3] - (T_ENU_OWN @ T_own_true)[:3, 3]))


@pytest.mark.parametrize("kind", ["sliding_window", "global"])
def test_a_drifting_peer_sending_its_corrected_path_is_placed_better_than_its_odometry(kind):
    """Issue 16's peer path that bends: a peer whose odometry drifts places its keyframes on one rigid
    ``t_p`` only as well as its drift allows; sending its back end's estimate (``comm.pose: estimate``,
    corrected by its own fixes) instead lets our graph fit the whole path."""
    own, T_frames, peer_world, _ = two_robot_graph(n=40)
    n = len(own)
    # the peer's odometry turns 1 mrad a step too far (twice the default odometry sigma): 4 m off at its end
    peer_odom = drifting([inv(T_frames) @ P for P in peer_world], 0.001)
    rng, peer = np.random.default_rng(9), SlidingWindow()
    sent_estimate = []
    for j, P in enumerate(peer_odom):  # the peer's own back end, its fixes on its own path
        peer.add_keyframe(j, P, _fix(peer_world[j], rng))
        sent_estimate.append(peer.estimate[j])  # what it sends right after the keyframe's step
    errors = {}
    for name, sent in (("odometry", peer_odom), ("estimate", sent_estimate)):
        b = SlidingWindow() if kind == "sliding_window" else GlobalGraph()
        rng = np.random.default_rng(10)
        for k, T in enumerate(own):
            b.add_keyframe(k, T, _fix(T, rng))
            j = n - 1 - k  # the peer drives back along our road: loop k <-> j, every 4th keyframe
            b.add_peer_gnss("r1", sent[j], _fix(peer_world[j], rng))
            if k % 4 == 0:
                b.add_loop("r1", k, sent[j], inv(own[k]) @ peer_world[j], j=j, loop_id=("r1", k, j))
        # in ENU, the frame the fixes are in (our own frame tilts with e: see the test above)
        T_enu_own, T_own_peer = inv(b.enu_transform()), b.frame_transform("r1")
        placed = [_enu_error(T_enu_own @ T_own_peer @ sent[j], peer_world[j]) for j in range(n)]
        mine = [_enu_error(T_enu_own @ b.trajectory()[k], own[k]) for k in range(n)]
        errors[name] = (max(placed), max(mine))
    # the drifted path is more than half a metre off its best rigid placement, the corrected one a few
    # decimetres at most (measured: window 1.16 against 0.14 m, global 0.64 against 0.13 m); with RTK our
    # own fixes hold our own path either way (0.04-0.06 m)
    assert errors["odometry"][0] > 0.5 and errors["estimate"][0] < errors["odometry"][0] / 3, errors
    assert errors["estimate"][1] < 0.06, errors


@pytest.mark.parametrize("kind", ["sliding_window", "global"])
def test_a_peer_s_fixes_on_its_settled_poses_place_its_path_better_than_on_the_poses_sent_at_once(kind):
    """``comm.pose: settled``: the newest keyframe of a drifting peer's window is the least certain one
    (later fixes still move it), so a fix tied to the pose sent right after the keyframe's step carries that
    error into our ``t_p``; tied to the pose the peer re-sends ``settle_after`` keyframes later, it does not.
    Scored on the peer's final path, placed in ENU by our frame transform."""
    own, T_frames, peer_world, _ = two_robot_graph(n=40)
    n, lag = len(own), 9
    peer_odom = drifting([inv(T_frames) @ P for P in peer_world], 0.001)
    rng, peer = np.random.default_rng(9), SlidingWindow()
    fixes = [_fix(peer_world[j], rng) for j in range(n)]
    at_once, settled = [], {}
    for j, P in enumerate(peer_odom):
        peer.add_keyframe(j, P, fixes[j])
        at_once.append(peer.estimate[j])
        if j >= lag:
            settled[j - lag] = peer.estimate[j - lag]  # what the peer's submap of keyframe j carries
    median = {}
    for name in ("at once", "settled"):
        b = SlidingWindow() if kind == "sliding_window" else GlobalGraph()
        rng = np.random.default_rng(10)
        for k, T in enumerate(own):
            b.add_keyframe(k, T, _fix(T, rng))
            j = n - 1 - k
            if name == "at once":
                b.add_peer_gnss("r1", at_once[j], fixes[j])
            elif k >= lag:  # the peer's keyframe k - lag, settled (its last ones never are)
                b.add_peer_gnss("r1", settled[k - lag], fixes[k - lag])
            if k % 4 == 0:
                b.add_loop("r1", k, at_once[j], inv(own[k]) @ peer_world[j], j=j, loop_id=("r1", k, j))
        T_enu_own, T_own_peer, final = inv(b.enu_transform()), b.frame_transform("r1"), peer.trajectory()
        median[name] = np.median([_enu_error(T_enu_own @ T_own_peer @ final[j], peer_world[j])
                                  for j in range(n)])
    # measured: 0.089 against 0.024 m (window), 0.091 against 0.021 m (global)
    assert median["settled"] < median["at once"] / 2.5, median
