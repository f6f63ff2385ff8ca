import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dslam.backend.global_graph import GlobalGraph
from dslam.backend.sliding_window import SlidingWindow
from dslam.core.geometry import inv, make_T, rot_z
from dslam.robot.shared_poses import SharedPoses
from tests.helpers import drifting
from tests.test_backend_gnss import _fix


@pytest.mark.parametrize("make", [SlidingWindow, GlobalGraph])
def test_what_a_robot_sent_and_its_final_trajectory_are_in_one_frame_when_anchored(make):
    """Issue 16: with GNSS, ``e``'s roll and pitch move as the fixes spread and the last pass corrects
    them, and every keyframe far from the first moves with them; a pose sent (settled, 9 keyframes on)
    then lies in another frame than the final trajectory, which a peer's one rigid transform cannot
    follow. Anchored where ``e`` first stood, the two agree (measured median: 0.059 against 0.020 m in
    the window, 0.059 against 0.012 m in the global graph)."""
    tilt = make_T(Rotation.from_rotvec([0.015, -0.02, 0]).as_matrix())  # odometry frame not level in ENU
    world, T = [], np.eye(4)
    for _ in range(70):  # a circle of 50 keyframes, then round again: own loops from keyframe 50 on
        world.append(T.copy())
        T = T @ make_T(rot_z(2 * np.pi / 50), np.array([4.0, 0, 0]))
    odom = drifting([inv(tilt) @ P for P in world], 0.001)
    median = {}
    for anchored in (False, True):
        b = make()
        shared, rng, settled = SharedPoses(b, anchored), np.random.default_rng(3), {}
        for k, P in enumerate(odom):
            b.add_keyframe(k, P, _fix(world[k], rng))
            shared.observe()
            if k >= 50:
                b.add_own_loop(k - 50, k, inv(world[k - 50]) @ world[k], loop_id=("own", k))
            if k >= 9:
                settled[k - 9] = shared.pose(k - 9)
        b.finish()
        final = shared.trajectory()
        median[anchored] = np.median([np.linalg.norm(settled[k][:3, 3] - final[k][:3, 3]) for k in settled])
    assert median[True] < median[False] / 2.5, median
    assert SharedPoses(GlobalGraph(), True).T_shared_odom().tolist() == np.eye(4).tolist()  # before GNSS
