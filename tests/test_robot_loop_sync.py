import numpy as np

from dslam.backend.null_backend import NullBackend
from dslam.loops.null_detector import NullLoopDetector
from dslam.loops.pcm import LoopHypothesis
from dslam.robot.loop_sync import LoopSync, NullLoopSync, make_loop_sync


class FakeDetector:
    """PCM's accepted sets, set by the test."""

    def __init__(self, name="r0"):
        self.pcm, self.name = {}, name

    def accepted(self, peer):
        return self.pcm.get(peer, [])


class FakeBackend:
    def __init__(self, keyframes, removable=True):
        self.estimate = {k: np.eye(4) for k in keyframes}
        self.added, self.removed, self.removable = [], [], removable

    def add_loop(self, peer, i, T_odom_peer, T_own_peer, j, loop_id):
        self.added.append(loop_id)

    def add_own_loop(self, i, j, T_i_j, loop_id):
        self.added.append(("own",) + loop_id)

    def remove_loop(self, loop_id):
        self.removed.append(loop_id)
        return self.removable


def _loop(i, j):
    return LoopHypothesis(i, j, np.eye(4), np.eye(4), np.eye(4))


def test_the_back_end_follows_pcm_adds_removes_and_waits_for_unseen_keyframes():
    det, be = FakeDetector(), FakeBackend(keyframes=[0, 1, 2])
    sync = LoopSync(det, be)
    det.pcm = {"r1": [_loop(1, 5), _loop(7, 6)]}  # own keyframe 7 is not in the back end yet
    sync.sync()
    assert be.added == [("r1", 1, 5)] and sync.fed == {("r1", 1, 5)}
    be.estimate[7] = np.eye(4)
    sync.sync()
    assert be.added == [("r1", 1, 5), ("r1", 7, 6)]
    det.pcm = {"r1": [_loop(7, 6)]}  # PCM dropped (1, 5)
    sync.sync()
    assert be.removed == [("r1", 1, 5)] and sync.fed == {("r1", 7, 6)}
    counts = sync.counts()
    assert counts == {"loops_in_backend": 1, "loops_accepted": [["r1", 7, 6]],
                      "loops_removed_from_backend": 1}


def test_a_loop_that_cannot_be_removed_is_not_counted_as_removed():
    det, be = FakeDetector(), FakeBackend(keyframes=[1], removable=False)
    sync = LoopSync(det, be)
    det.pcm = {"r1": [_loop(1, 5)]}
    sync.sync()
    det.pcm = {"r1": []}
    sync.sync()
    assert be.removed == [("r1", 1, 5)] and sync.removed == 0 and sync.fed == set()


def test_without_loops_or_back_end_nothing_is_synced():
    assert isinstance(make_loop_sync(False, True, NullLoopDetector(), FakeBackend([])), NullLoopSync)
    assert isinstance(make_loop_sync(True, False, FakeDetector(), NullBackend()), NullLoopSync)
    null = NullLoopSync()
    null.sync()
    assert null.counts() == {"loops_in_backend": 0, "loops_accepted": [], "loops_removed_from_backend": 0}


def test_the_null_back_end_keeps_odometry_and_knows_no_peer():
    be = NullBackend()
    T = np.diag([1.0, 1.0, 1.0, 1.0])
    T[0, 3] = 4.0
    be.add_keyframe(0, T)
    be.add_loop("r1", 0, np.eye(4), np.eye(4), j=3, loop_id=("r1", 0, 3))
    assert be.trajectory()[0] is T and be.frame_transform("r1") is None and not be.remove_loop(("r1", 0, 3))
    assert be.step_ms == [] and be.peers == {}


def test_the_null_loop_detector_accepts_nothing():
    det = NullLoopDetector()
    det.add_own(0, None, np.eye(4), None, t=0.0)
    det.add_peer("r1", 0, None, np.eye(4), t=0.0)
    assert det.pcm == {} and det.accepted("r1") == [] and det.take_outbox() == []
    assert det.unfit_shared("r1", 0, 0)[0] == "LoopsOff" and det.refused == {}
    det.add_shared("r1", 0, 0, np.zeros(3), 0.9)
    assert det.accepted("r1") == []


def test_own_loops_go_to_the_back_end_as_own_loops_once_both_keyframes_are_in_it():
    det, be = FakeDetector("r0"), FakeBackend(keyframes=[0, 1, 2])
    sync = LoopSync(det, be)
    det.pcm = {"r0": [_loop(0, 2), _loop(1, 3)], "r1": [_loop(1, 3)]}  # own keyframe 3 is not in yet
    sync.sync()
    assert sorted(be.added) == [("own", "r0", 0, 2), ("r1", 1, 3)]
    be.estimate[3] = np.eye(4)
    sync.sync()
    assert ("own", "r0", 1, 3) in be.added and len(be.added) == 3
