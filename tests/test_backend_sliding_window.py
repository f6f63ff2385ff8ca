import numpy as np

from dslam.backend.sliding_window import SlidingWindow, SlidingWindowParams
from dslam.core.geometry import inv
from tests.helpers import drifting as _drifting
from tests.helpers import two_robot_graph as _truth


def test_window_without_loops_follows_odometry():
    own, *_ = _truth()
    sw = SlidingWindow(SlidingWindowParams(window_keyframes=10))
    for k, T in enumerate(own):
        sw.add_keyframe(k, T)
    est = sw.trajectory()
    assert len(est) == len(own)
    assert max(np.linalg.norm(est[k][:3, 3] - own[k][:3, 3]) for k in est) < 1e-3
    assert len(sw.step_ms) == len(own)


def test_loops_recover_the_frame_transform_and_reach_marginalised_keys():
    own, T_frames, peer_world, peer_odom = _truth()
    sw = SlidingWindow(SlidingWindowParams(window_keyframes=10))
    for k, T in enumerate(own):
        sw.add_keyframe(k, T)
    # loops to early own keyframes (long marginalised) and to recent ones
    for i in (2, 5, 8, 20, 25):
        j = len(own) - 1 - i
        T_own_peer = inv(own[i]) @ peer_world[j]
        sw.add_loop("r1", i, peer_odom[j], T_own_peer)
    T_est = sw.frame_transform("r1")
    err = inv(T_frames) @ T_est
    assert np.linalg.norm(err[:2, 3]) < 0.05 and abs(np.arctan2(err[1, 0], err[0, 0])) < 1e-3
    assert sw.frame_transform("nobody") is None


def test_loops_correct_drift_inside_the_window():
    own, T_frames, peer_world, peer_odom = _truth()
    odo = _drifting(own, 0.003)
    # a noise model that admits the injected drift (3 mrad a step)
    sw = SlidingWindow(SlidingWindowParams(window_keyframes=10, odom_sigmas=[0.003] * 3 + [0.02] * 3))
    for k, T in enumerate(odo):
        sw.add_keyframe(k, T)
        # early loops fix the frame transform before drift builds up; later ones then show the drift
        if k in (2, 4, 6) or k >= 20:
            j = len(own) - 1 - k
            sw.add_loop("r1", k, peer_odom[j], inv(own[k]) @ peer_world[j])
    # compare positions in our frame: the window's end agrees with the truth better than odometry does
    last = len(own) - 1
    odom_err = np.linalg.norm(odo[last][:3, 3] - own[last][:3, 3])
    sw_err = np.linalg.norm(sw.trajectory()[last][:3, 3] - own[last][:3, 3])
    assert odom_err > 4.0 and sw_err < 0.6 * odom_err
    frames_err = inv(T_frames) @ sw.frame_transform("r1")
    assert np.linalg.norm(frames_err[:2, 3]) < 0.3


def test_the_global_pass_corrects_the_past_as_the_global_graph_does():
    from dslam.backend import GlobalGraph, GlobalParams
    from dslam.core.geometry import inv
    from tests.helpers import circle_keyframes, drifting

    odom = [0.003] * 3 + [0.02] * 3
    truth = circle_keyframes(90)  # 63 keyframes a lap
    odo = drifting(truth, 0.003)

    def run(backend):
        for k, T in enumerate(odo):
            backend.add_keyframe(k, T)
            if k >= 70:
                backend.add_own_loop(k - 63, k, inv(truth[k - 63]) @ truth[k], loop_id=("r0", k - 63, k))
        backend.finish()
        est = backend.trajectory()
        return np.array([np.linalg.norm(est[k][:3, 3] - truth[k][:3, 3]) for k in range(90)])

    window = SlidingWindow(SlidingWindowParams(odom_sigmas=odom, global_pass=False))
    passes = SlidingWindow(SlidingWindowParams(odom_sigmas=odom, global_pass_every=5))
    alone, with_pass = run(window), run(passes)
    glob = run(GlobalGraph(GlobalParams(odom_sigmas=odom)))
    assert alone[:80].max() > 5.0  # the window alone leaves the lap's drift in the past
    assert with_pass.max() < 1.1 * glob.max() and with_pass.max() < 0.5 * alone.max()
    # loops from keyframe 70 on: a pass at 70, then at most one per 5 keyframes, and the last at the end
    assert passes.pass_.passes == 5 and window.pass_ is None
    assert len(passes.step_ms) == len(window.step_ms) + passes.pass_.passes


def test_after_the_last_pass_trajectory_and_frame_transforms_are_the_global_graphs():
    from dslam.backend import GlobalGraph, GlobalParams
    from dslam.core.geometry import inv
    from tests.helpers import drifting, two_robot_graph

    own, T_frames, peer_world, peer_odom = two_robot_graph(40)
    odo = drifting(own, 0.003)
    odom = [0.003] * 3 + [0.02] * 3
    sw = SlidingWindow(SlidingWindowParams(odom_sigmas=odom))
    gl = GlobalGraph(GlobalParams(odom_sigmas=odom))
    for b in (sw, gl):
        for k, T in enumerate(odo):
            b.add_keyframe(k, T)
            if k in (5, 30, 35):
                j = 39 - k
                b.add_loop("r1", k, peer_odom[j], inv(own[k]) @ peer_world[j], j=j, loop_id=("r1", k, j))
        # a loop far back, outside the window
        b.add_loop("r1", 2, peer_odom[37], inv(own[2]) @ peer_world[37], j=37, loop_id=("r1", 2, 37))
    online = sw.frame_transform("r1")
    sw.finish()
    assert sw.final and np.allclose(sw.frame_transform("r1"), gl.frame_transform("r1"), atol=1e-6)
    assert not np.allclose(online, sw.frame_transform("r1"), atol=1e-6)
    est, ref = sw.trajectory(), gl.trajectory()
    assert max(np.abs(est[k] - ref[k]).max() for k in ref) < 1e-6


def test_a_smoother_that_throws_falls_back_on_the_global_graph_and_the_robot_goes_on():
    """The N = 4 procedural team once died on gtsam 4.3's "Asking to remove variables from the variable
    index that are not unused" (a known IncrementalFixedLagSmoother bug on factor removal)."""
    from dslam.backend.global_graph import GlobalGraph
    from dslam.backend.replay import replay

    own, T_frames, peer_world, peer_odom = _truth()
    sw = SlidingWindow(SlidingWindowParams(window_keyframes=10))

    class Failing:  # the smoother, throwing at its 15th update as gtsam 4.3's did
        def __init__(self, real):
            self.real, self.calls = real, 0

        def update(self, *a):
            self.calls += 1
            if self.calls == 15:
                raise ValueError("Asking to remove variables from the variable index that are not unused")
            return self.real.update(*a)

        def __getattr__(self, name):
            return getattr(self.real, name)

    sw.smoother = Failing(sw.smoother)
    for k, T in enumerate(own):
        sw.add_keyframe(k, T)
        if k in (12, 20, 26):
            j = len(own) - 1 - k
            sw.add_loop("r1", k, peer_odom[j], inv(own[k]) @ peer_world[j], j=j, loop_id=("r1", k, j))
    sw.remove_loop(("r1", 20, len(own) - 21))  # removal goes on through the global graph too
    sw.finish()
    assert sw.broken.startswith("ValueError") and len(sw.trajectory()) == len(own)
    reference = replay(sw.inputs, GlobalGraph())  # what the global baseline makes of the same inputs
    assert all(np.allclose(sw.trajectory()[k], reference.trajectory()[k], atol=1e-6) for k in range(len(own)))
    err = inv(T_frames) @ sw.frame_transform("r1")
    assert np.linalg.norm(err[:2, 3]) < 0.05
