import numpy as np

from dslam.core.geometry import inv, se2_to_T, transform_points
from dslam.eval.loops import planar_error
from dslam.loops.detector import LoopDetector, LoopParams, PlaceDescriptor
from tests.helpers import box_scene, grid_seen_from

SCENE = box_scene(5, n_boxes=90, extent=120.0)


def _robot_poses():
    """A drives east along y = 0; B drives west along y = 3 over the same street, from another frame."""
    A = [se2_to_T(-40.0 + 4.0 * k, 0.0, 0.02 * np.sin(k)) for k in range(20)]
    B = [se2_to_T(40.0 - 4.0 * k, 3.0, np.pi + 0.02 * np.cos(k)) for k in range(20)]
    return A, B


def _local(T):
    pts = transform_points(inv(T), SCENE)
    return pts[np.linalg.norm(pts[:, :2], axis=1) < 50]


def test_detector_finds_true_loops_between_two_robots():
    A, B = _robot_poses()
    T_odomB_world = se2_to_T(7.0, -3.0, 0.7)  # B's odometry frame is unknown to A
    det = LoopDetector(LoopParams())
    for k, T in enumerate(A):
        det.add_own(k, grid_seen_from(SCENE, T), T, _local(T))
    for k, T in enumerate(B):
        det.add_peer("b", k, grid_seen_from(SCENE, T), T_odomB_world @ T)
    loops = det.accepted("b")
    assert len(loops) >= 10
    for loop in loops:
        t, y = planar_error(loop.T_own_peer, inv(A[loop.i]) @ B[loop.j])
        assert t < 0.3 and y < 0.5
    assert len([q for q in det.queries if q.peer == "b"]) == 20 and det.timing_ms["descriptor"]


def test_scan_context_detector_runs_on_the_same_interface():
    A, B = _robot_poses()
    det = LoopDetector(LoopParams(descriptor=PlaceDescriptor.SCAN_CONTEXT))
    for k, T in enumerate(A[:6]):
        det.add_own(k, grid_seen_from(SCENE, T), T, _local(T))
    for k, T in enumerate(B[12:]):
        det.add_peer("b", k, grid_seen_from(SCENE, T), T)
    assert det.recognizer.name == "scan_context" and len(det.queries) == 8  # A's 6 keyframes span 20 m


import pytest  # noqa: E402


@pytest.mark.parametrize("mode", ["estimate", "refine"])
def test_grid_merging_gives_or_refines_the_coarse_pose(mode):
    from dslam.loops.grid_merge import GridMergeUse

    A, B = _robot_poses()
    T_odomB_world = se2_to_T(7.0, -3.0, 0.7)
    det = LoopDetector(LoopParams(grid_merge=GridMergeUse(mode=mode)))
    for k, T in enumerate(A[:12]):
        det.add_own(k, grid_seen_from(SCENE, T), T, _local(T))
    for k, T in enumerate(B[:12]):
        det.add_peer("b", k, grid_seen_from(SCENE, T), T_odomB_world @ T)
    near = [c for c in det.candidates
            if planar_error(se2_to_T(*c.coarse), inv(A[c.own_kf]) @ B[c.peer_kf])[0] < 1.0]
    assert len(det.candidates) >= 4 and len(near) >= 0.8 * len(det.candidates)
    assert len(det.accepted("b")) >= 4


def test_a_robot_closes_loops_on_its_own_path_but_not_with_its_recent_keyframes():
    from dslam.loops.detector import IntraParams
    from tests.helpers import circle_keyframes, drifting

    truth = circle_keyframes(85)  # 63 keyframes a lap: keyframes 63-84 revisit 0-21
    odo = drifting(truth, 0.0005)
    det = LoopDetector(LoopParams(intra=IntraParams(min_travel_m=60.0)), "a")
    for k, (T, T_odo) in enumerate(zip(truth, odo)):
        det.add_own(k, grid_seen_from(SCENE, T), T_odo, _local(T))
    loops = det.accepted("a")
    assert len(loops) >= 8
    for loop in loops:
        assert loop.j - loop.i >= 15  # 60 m of path at least
        t, y = planar_error(loop.T_own_peer, inv(truth[loop.i]) @ truth[loop.j])
        assert t < 0.3 and y < 0.5
    intra = [q for q in det.queries if q.peer == "a"]
    assert len(intra) == 85 - 16 and all(q.db_size == q.peer_kf - 15 for q in intra)
    off = LoopDetector(LoopParams(intra=IntraParams(enabled=False)), "a")
    for k, (T, T_odo) in enumerate(zip(truth[:70], odo[:70])):
        off.add_own(k, grid_seen_from(SCENE, T), T_odo, _local(T))
    assert off.accepted("a") == [] and off.queries == []
