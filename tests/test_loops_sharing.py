"""The receiving side of loops a peer verified (dslam.loops.sharing): parked until the peer's submap is
here, bounded per peer keyframe and in what waits, entered with the pose the peer's submap gave."""

import numpy as np

from dslam.core.geometry import se2_to_T
from dslam.loops.detector import LoopDetector, LoopParams
from dslam.loops.se2 import to_xyyaw
from dslam.loops.sharing import MAX_PENDING, MAX_PER_PEER_KEYFRAME
from tests.helpers import box_scene, grid_seen_from
from tests.test_loops_detector import _local

SCENE = box_scene(5, n_boxes=90, extent=120.0)


def _robot_a(n=6):
    """Robot a with ``n`` keyframes 4 m apart along x, stamped 10 s on."""
    det = LoopDetector(LoopParams(), "a")
    for k in range(n):
        T = se2_to_T(4.0 * k, 0.0, 0.0)
        det.add_own(k, grid_seen_from(SCENE, T), T, _local(T), t=10.0 + k)
    return det


def _from_b(det, kf, at_a_kf, t=100.0):
    """b's submap of its keyframe ``kf``, taken where a's keyframe ``at_a_kf`` stands."""
    T = se2_to_T(4.0 * at_a_kf, 0.0, 0.0)
    det.add_peer("b", kf, grid_seen_from(SCENE, T), T, t=t)


def test_a_loop_waits_for_its_submap_and_is_refused_if_the_pair_turns_out_to_be_ours():
    det = _robot_a()
    T_b_a = to_xyyaw(np.eye(4))
    assert det.unfit_shared("b", 2, 7) is None
    det.add_shared("b", 2, 7, T_b_a, 0.8)  # b's keyframe 7 not here: waits
    det.add_shared("b", 3, 8, T_b_a, 0.8)
    assert not det.received and len(det.shared.pending["b"]) == 2
    _from_b(det, 7, 2)
    assert [(s.own_kf, s.peer_kf) for s in det.received] == [(2, 7)]  # its submap came: taken
    assert np.array_equal(det.pcm["b"].loops[-1].T_odom_peer, det.peer_poses["b"][7])
    _from_b(det, 8, 3, t=0.0)  # older than our keyframe 3: a pair we verify, the loop was not b's to send
    assert det.refused == {"NotOurs": 1} and len(det.received) == 1 and not det.shared.pending["b"]


def test_what_waits_and_what_one_peer_keyframe_takes_are_bounded():
    det = _robot_a()
    for i in range(MAX_PENDING + 5):  # submaps that never come: the oldest waiting loops give way
        assert det.unfit_shared("b", 0, 1000 + i) is None
        det.add_shared("b", 0, 1000 + i, np.zeros(3), 0.8)
    assert det.unfit_shared("b", 0, 1000 + MAX_PENDING)[0] == "RepeatedLoop"  # it waits already
    waiting = det.shared.pending["b"]
    assert len(waiting) == MAX_PENDING and det.refused == {"Expired": 5} and (0, 1005) in waiting
    det.add_shared("b", 1, 7, np.zeros(3), 0.8)  # a loop that comes just before its submap still gets in
    _from_b(det, 7, 1)
    assert [(s.own_kf, s.peer_kf) for s in det.received] == [(1, 7)]
    assert det.refused == {"Expired": 6} and (0, 1005) not in waiting and len(waiting) == MAX_PENDING - 1
    _from_b(det, 0, 0)
    for own in range(MAX_PER_PEER_KEYFRAME):
        assert det.unfit_shared("b", own, 0) is None
        det.add_shared("b", own, 0, to_xyyaw(se2_to_T(4.0 * own, 0.0, 0.0)), 0.8)  # T_b0_a(own)
    assert det.unfit_shared("b", MAX_PER_PEER_KEYFRAME, 0)[0] == "LoopLimit"
    assert len(det.received) == MAX_PER_PEER_KEYFRAME + 1
    for s in det.received[1:]:  # T_a(own)_b0: b's keyframe 0 lies 4 m * own behind a's keyframe
        assert np.allclose(s.xyyaw, [-4.0 * s.own_kf, 0.0, 0.0])
