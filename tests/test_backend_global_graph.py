import numpy as np
import pytest

from dslam.backend import BackendKind, GlobalGraph, GlobalParams, SlidingWindow, SlidingWindowParams, Solver
from dslam.backend.factory import make_backend
from dslam.backend.null_backend import NullBackend
from dslam.config.schema import BackendConfig
from dslam.core.geometry import inv, make_T, rot_z
from tests.helpers import drifting, two_robot_graph

ODOM = [0.003] * 3 + [0.02] * 3  # admits the injected drift of 3 mrad a step


def _feed(backend, own, odo, peer_world, peer_odom, loops_at):
    for k, T in enumerate(odo):
        backend.add_keyframe(k, T)
        if k in loops_at:
            j = len(own) - 1 - k
            backend.add_loop("r1", k, peer_odom[j], inv(own[k]) @ peer_world[j], j=j, loop_id=("r1", k, j))
    return backend


def _positions(traj):
    return np.array([traj[k][:3, 3] for k in sorted(traj)])


@pytest.mark.parametrize("solver", list(Solver))
def test_global_agrees_with_the_sliding_window_on_a_small_problem(solver):
    """Eight keyframes fit one window of ten: both solve the same graph and must agree (to a few mm: iSAM2
    takes one Gauss-Newton step per update, LM iterates to convergence)."""
    own, T_frames, peer_world, peer_odom = two_robot_graph(8)
    odo = drifting(own, 0.003)
    loops = {1, 3, 5, 7}
    sw = _feed(SlidingWindow(SlidingWindowParams(window_keyframes=10, odom_sigmas=ODOM)), own, odo,
               peer_world, peer_odom, loops)
    gl = _feed(GlobalGraph(GlobalParams(solver=solver, odom_sigmas=ODOM)), own, odo, peer_world, peer_odom,
               loops)
    gap = np.abs(_positions(sw.trajectory()) - _positions(gl.trajectory())).max()
    correction = np.abs(_positions(sw.trajectory()) - _positions(dict(enumerate(odo)))).max()
    assert gap < 5e-3 and correction > 20 * gap
    assert np.abs(sw.frame_transform("r1") - gl.frame_transform("r1")).max() < 1e-3


@pytest.mark.parametrize("solver", list(Solver))
def test_global_recovers_the_frame_transform_and_corrects_all_of_the_past(solver):
    own, T_frames, peer_world, peer_odom = two_robot_graph(30)
    odo = drifting(own, 0.003)
    gl = _feed(GlobalGraph(GlobalParams(solver=solver, odom_sigmas=ODOM)), own, odo, peer_world, peer_odom,
               set(range(0, 30, 3)))
    err = inv(T_frames) @ gl.frame_transform("r1")
    assert np.linalg.norm(err[:2, 3]) < 0.1
    truth, odo_err = _positions(dict(enumerate(own))), _positions(dict(enumerate(odo)))
    est_err = np.linalg.norm(_positions(gl.trajectory()) - truth, axis=1)
    assert est_err.max() < 0.2 * np.linalg.norm(odo_err - truth, axis=1).max()
    assert len(gl.step_ms) == 30 + 10


@pytest.mark.parametrize("make", [lambda: SlidingWindow(SlidingWindowParams(window_keyframes=10,
                                                                             odom_sigmas=ODOM)),
                                  lambda: GlobalGraph(GlobalParams(solver=Solver.ISAM2, odom_sigmas=ODOM)),
                                  lambda: GlobalGraph(GlobalParams(solver=Solver.LM, odom_sigmas=ODOM))])
def test_a_removed_loop_stops_acting(make):
    """A wrong loop pulls the trajectory; removing it (PCM dropped it) restores the clean answer."""
    own, T_frames, peer_world, peer_odom = two_robot_graph(8)
    clean = _feed(make(), own, own, peer_world, peer_odom, {1, 4})
    dirty = _feed(make(), own, own, peer_world, peer_odom, {1, 4})
    wrong = inv(own[6]) @ peer_world[1] @ make_T(rot_z(0.05), np.array([0.4, -0.4, 0.0]))
    dirty.add_loop("r1", 6, peer_odom[1], wrong, j=1, loop_id="bad")
    moved = np.abs(_positions(dirty.trajectory()) - _positions(clean.trajectory())).max()
    assert dirty.remove_loop("bad")
    back = np.abs(_positions(dirty.trajectory()) - _positions(clean.trajectory())).max()
    assert moved > 0.04 and back < 0.01 * moved
    assert not dirty.remove_loop("never added")


def test_a_marginalised_loop_cannot_be_removed():
    own, T_frames, peer_world, peer_odom = two_robot_graph(30)
    sw = _feed(SlidingWindow(SlidingWindowParams(window_keyframes=5)), own, own, peer_world, peer_odom, {2})
    assert not sw.remove_loop(("r1", 2, 27))  # its keyframe left the window long ago
    sw.add_keyframe(30, own[-1] @ make_T(np.eye(3), np.array([4.0, 0, 0])))  # the smoother still works


def test_config_selects_the_back_end():
    assert isinstance(make_backend(BackendConfig.model_validate("global")), GlobalGraph)
    assert isinstance(make_backend(BackendConfig(kind=BackendKind.SLIDING_WINDOW)), SlidingWindow)
    assert isinstance(make_backend(BackendConfig(enabled=False)), NullBackend)
    cfg = BackendConfig.model_validate({"kind": "global", "global_graph": {"solver": "lm"}})
    assert make_backend(cfg).params.solver is Solver.LM


def test_replay_gives_another_back_end_the_same_problem():
    from dslam.backend.replay import replay

    own, T_frames, peer_world, peer_odom = two_robot_graph(12)
    sw = _feed(SlidingWindow(SlidingWindowParams(window_keyframes=20, odom_sigmas=ODOM)), own,
               drifting(own, 0.003), peer_world, peer_odom, {2, 5, 9})
    sw.remove_loop(("r1", 5, 6))
    again = replay(sw.inputs, GlobalGraph(GlobalParams(odom_sigmas=ODOM)))
    assert len(again.step_ms) == len(sw.step_ms) == 12 + 3 + 1
    assert np.abs(_positions(sw.trajectory()) - _positions(again.trajectory())).max() < 1e-6
    with pytest.raises(ValueError, match="unknown"):
        replay([("teleport", 1)], again)  # not an event of dslam.backend.events


def _own_loops(backend, truth, odo, revisit_from=70, lap=63):
    """Feed a drifting robot's keyframes with loops from keyframe k back to k - lap (the same place)."""
    for k, T in enumerate(odo):
        backend.add_keyframe(k, T)
        if k >= revisit_from:
            i = k - lap
            backend.add_own_loop(i, k, inv(truth[i]) @ truth[k], loop_id=("r0", i, k))
    return backend


@pytest.mark.parametrize("solver", list(Solver))
def test_a_drifting_robot_revisiting_its_start_is_corrected_by_its_own_loops(solver):
    from tests.helpers import circle_keyframes

    truth = circle_keyframes(90)  # 63 keyframes a lap
    odo = drifting(truth, 0.003)
    gl = _own_loops(GlobalGraph(GlobalParams(solver=solver, odom_sigmas=ODOM)), truth, odo)
    est, tr = gl.trajectory(), dict(enumerate(truth))
    err = np.linalg.norm(_positions(est) - _positions(tr), axis=1)
    odo_err = np.linalg.norm(_positions(dict(enumerate(odo))) - _positions(tr), axis=1)
    # the loops close the lap (to cm); what drifted before the first one is only spread over the lap
    closure = max(np.linalg.norm((inv(est[k - 63]) @ est[k])[:3, 3] - (inv(tr[k - 63]) @ tr[k])[:3, 3])
                  for k in range(70, 90))
    assert odo_err.max() > 8.0 and err.max() < 0.3 * odo_err.max() and closure < 0.05
    assert any(type(e).__name__ == "OwnLoopAdded" for e in gl.inputs)


def test_own_loops_move_the_sliding_window_and_replay_into_the_global_graph():
    from dslam.backend.replay import replay
    from tests.helpers import circle_keyframes

    truth = circle_keyframes(90)
    odo = drifting(truth, 0.003)
    params = SlidingWindowParams(window_keyframes=10, odom_sigmas=ODOM, global_pass=False)
    sw = _own_loops(SlidingWindow(params), truth, odo)
    last = np.linalg.norm(sw.trajectory()[89][:3, 3] - truth[89][:3, 3])
    assert last < 0.4 * np.linalg.norm(odo[89][:3, 3] - truth[89][:3, 3])  # the window follows its loops
    assert sw.remove_loop(("r0", 89 - 63, 89))  # the newest loop is still in the window
    again = replay(sw.inputs, GlobalGraph(GlobalParams(odom_sigmas=ODOM)))
    assert len(again.step_ms) == len(sw.step_ms)
