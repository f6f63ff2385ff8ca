import numpy as np

from dslam.comm.codec import MAX_POINTS, decode, encode
from dslam.comm.messages import Header
from dslam.frontend.keyframes import Keyframe
from dslam.grids.heightgrid import HeightGrid
from dslam.robot.publisher import submap_messages


def test_a_keyframe_cloud_over_the_codec_limit_is_thinned_not_an_error():
    """Issue 18: a 3D cloud over the limit made encode raise in the middle of a robot's keyframe."""
    cloud = np.random.default_rng(0).uniform(-50, 50, (MAX_POINTS + 1234, 3))
    kf = Keyframe(id=0, frame_index=0, t=0.0, T_odom_lidar=np.eye(4), cloud=cloud)
    grid = HeightGrid(np.zeros((4, 4), np.float32), np.ones((4, 4), bool), 1.0)
    msgs = submap_messages(Header("r0", 0, 0.0, np.eye(4)), [kf], grid)
    back = decode(encode(msgs["3d"]))
    assert len(back.points) == MAX_POINTS


def test_a_resumed_robot_sends_its_last_submaps_again(tiny_sim_static):
    """A resumed robot is a new incarnation with nothing to resend on request: a submap a peer missed just
    before the stop would be lost for good (issue 18 review). It sends its last keyframes' submaps again."""
    from dslam.comm.inprocess import InProcessBus
    from dslam.comm.messages import TOPIC, MsgKind
    from dslam.config.loader import validate
    from dslam.robot import Robot
    from dslam.robot.publisher import RESEND_AFTER_RESUME

    cfg = validate({"robots": [{"name": "r0", "start": 0, "stop": 60},
                               {"name": "r1", "start": 0, "stop": 9}]})
    bus, seen = InProcessBus(), []
    bus.subscribe("r1", TOPIC[MsgKind.SUBMAP_25D], lambda s, p, t: seen.append(decode(p).header.keyframe_id))
    robot = Robot("r0", cfg, bus)
    robot.publisher.muted = True  # as while its checkpoint is replayed
    for i in range(60):
        robot.step(tiny_sim_static.frame(i))
    bus.flush()
    assert seen == [] and len(robot.keyframes) > RESEND_AFTER_RESUME
    robot.publisher.muted = False
    assert robot.publisher.resend_recent() == RESEND_AFTER_RESUME
    bus.flush()
    assert seen == [k.id for k in robot.keyframes[-RESEND_AFTER_RESUME:]]


def test_a_resumed_robot_sends_its_last_loops_again():
    """A loop sent just before a stop, lost in flight, would be lost for good: the peer does not verify the
    pair itself (loops.verify: newer). The last loops go out again with the submaps; the peer drops a
    repeat (tests/test_robot.py)."""
    from dslam.comm.inprocess import InProcessBus
    from dslam.comm.messages import TOPIC, LoopClosure, MsgKind
    from dslam.config.schema import CommConfig
    from dslam.robot.publisher import RESEND_AFTER_RESUME, Publisher

    bus, heard = InProcessBus(), []
    bus.subscribe("r1", TOPIC[MsgKind.LOOP], lambda s, p, t: heard.append(decode(p).receiver_kf))
    pub = Publisher("r0", CommConfig(), bus)
    pub.muted = True  # as while its checkpoint is replayed: the loops are found again, not sent
    n = RESEND_AFTER_RESUME * 4 + 3
    for k in range(n):
        loop = LoopClosure(Header("r0", k, float(k), np.eye(4)), "r1", k, np.zeros(3), 0.8)
        pub.publish_loop(loop, float(k))
    bus.flush()
    assert heard == []
    pub.muted = False
    assert pub.resend_recent() == RESEND_AFTER_RESUME * 4
    bus.flush()
    assert heard == list(range(n - RESEND_AFTER_RESUME * 4, n))
