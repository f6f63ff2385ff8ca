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
