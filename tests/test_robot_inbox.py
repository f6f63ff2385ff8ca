import numpy as np

from dslam.comm.codec import encode
from dslam.comm.inprocess import InProcessBus
from dslam.comm.messages import Header, Submap25D, Variant
from dslam.robot.inbox import PeerInbox
from dslam.robot.journal import NullJournal


class Recorder(NullJournal):
    def __init__(self):
        self.messages = []

    def message(self, sender, payload, t):
        self.messages.append((sender, t))


def _submap(robot="r1", kf=0):
    return encode(Submap25D(Header(robot, kf, 1.0, np.eye(4)), 1.0, np.zeros((8, 8), np.float32),
                            np.ones((8, 8), bool)))


def test_the_inbox_hands_on_good_messages_and_counts_what_it_drops():
    handed, journal = [], Recorder()
    inbox = PeerInbox("r0", [Variant.D25], InProcessBus(),
                      lambda s, m, t: handed.append((s, m.header.keyframe_id)), journal)
    inbox.on_payload("r1", _submap(kf=2), 1.0)
    inbox.on_payload("r1", _submap(kf=2)[:-5], 1.1)  # truncated
    inbox.on_payload("r2", _submap(robot="r1", kf=4), 1.2)  # claims to be another robot
    inbox.on_payload("r1", b"\x01" * 40, 1.3)  # not a message
    inbox.on_payload("r0", _submap(robot="r0", kf=5), 1.4)  # under our own name (its loops are ours)
    assert handed == [("r1", 2)] and journal.messages == [("r1", 1.0)]  # only what was accepted is journaled
    assert inbox.rejected == {"TruncatedMessage": 1, "SenderMismatch": 1, "MalformedMessage": 1, "OwnName": 1}
    counts = inbox.counts()
    assert counts["submaps_received"] == {"r1": 1} and counts["peer_gnss_fixes"] == 0


def test_the_inbox_listens_on_the_bus():
    bus, handed = InProcessBus(), []
    PeerInbox("r0", [Variant.D25], bus, lambda s, m, t: handed.append(s), NullJournal())
    from dslam.comm.messages import TOPIC, MsgKind

    bus.publish("r1", TOPIC[MsgKind.SUBMAP_25D], _submap(), 0.0)
    bus.flush()
    assert handed == ["r1"]


def test_strangers_repeats_and_messages_the_robot_fails_on_are_dropped_counted_and_never_journaled():
    journal, calls = Recorder(), []

    def handler(sender, msg, t):
        calls.append(msg.header.keyframe_id)
        if msg.header.keyframe_id == 7:
            raise RuntimeError("Indeterminate linear system")  # what a hostile input once made gtsam say

    inbox = PeerInbox("r0", [Variant.D25], InProcessBus(), handler, journal, team={"r0", "r1"})
    inbox.on_payload("r9", _submap(robot="r9", kf=1), 1.0)  # not in the team
    inbox.on_payload("r1", _submap(kf=3), 1.1)
    for _ in range(50):  # the same keyframe over and over: the descriptor database must not grow
        inbox.on_payload("r1", _submap(kf=3), 1.2)
    inbox.on_payload("r1", _submap(kf=7), 1.3)  # the robot fails on it: counted, not journaled
    inbox.on_payload("r1", _submap(kf=8), 1.4)  # and goes on
    assert calls == [3, 7, 8] and journal.messages == [("r1", 1.1), ("r1", 1.4)]
    assert inbox.rejected == {"UnknownSender": 1, "RepeatedKeyframe": 50, "HandlerError": 1}
    assert inbox.counts()["submaps_received"] == {"r1": 2}


def test_two_variants_of_one_keyframe_are_both_taken():
    from dslam.comm.messages import Submap2D

    kinds = []
    inbox = PeerInbox("r0", [Variant.D25], InProcessBus(), lambda s, m, t: kinds.append(type(m).__name__),
                      NullJournal())
    two_d = encode(Submap2D(Header("r1", 3, 1.0, np.eye(4)), 1.0, np.zeros((8, 8), np.int8)))
    inbox.on_payload("r1", two_d, 1.0)
    inbox.on_payload("r1", _submap(kf=3), 1.0)
    inbox.on_payload("r1", _submap(kf=3), 1.1)  # the same variant again: a repeat
    assert kinds == ["Submap2D", "Submap25D"] and inbox.rejected == {"RepeatedKeyframe": 1}


def test_a_check_that_fails_is_counted_like_a_handler_that_fails():
    """The robot's check of a message (for a loop: the loop detector's) runs inside the same guard as its
    handler: an error there is counted and the inbox goes on."""
    def check(msg):
        if msg.header.keyframe_id == 4:
            raise KeyError(4)

    journal, handed = Recorder(), []
    inbox = PeerInbox("r0", [Variant.D25], InProcessBus(),
                      lambda s, m, t: handed.append(m.header.keyframe_id), journal, check=check)
    for kf in (3, 4, 5):
        inbox.on_payload("r1", _submap(kf=kf), 1.0)
    assert handed == [3, 5] and inbox.rejected == {"HandlerError": 1} and len(journal.messages) == 2
