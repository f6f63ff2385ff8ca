import numpy as np

from dslam.core.geometry import make_T, rot_z
from dslam.mapping.global_map import GlobalMap, GlobalMapParams


def _cube(n=4000, seed=0, side=10.0):
    return np.random.default_rng(seed).uniform(-side / 2, side / 2, (n, 3))


def test_voxel_filter_bounds_the_map():
    m = GlobalMap(GlobalMapParams(voxel_m=1.0))
    pts = _cube()
    for k in range(5):  # the same place seen five times: the map does not grow
        m.add(("r0", k), pts + 0.01 * k, np.eye(4))
    cloud = m.cloud()
    assert len(cloud) <= 12**3  # at most one point per voxel of the 10 m cube (plus its border)
    lo = np.min([a.world.min(axis=0) for a in m.anchors.values()], axis=0) - 0.5  # open3d's voxel origin
    keys = np.floor((cloud - lo) / 1.0 + 1e-6).astype(int)
    assert len(np.unique(keys, axis=0)) == len(cloud)  # one point (the centroid) per voxel
    assert np.abs(cloud).max() <= 5.05


def test_only_moved_anchors_are_retransformed_and_follow_their_pose():
    m = GlobalMap(GlobalMapParams(voxel_m=0.1))
    for k in range(10):
        m.add(("r0", k), _cube(200, k, 2.0), make_T(np.eye(3), np.array([10.0 * k, 0, 0])))
    before = m.retransformed
    poses = {("r0", k): make_T(np.eye(3), np.array([10.0 * k, 0, 0])) for k in range(10)}
    poses[("r0", 9)] = make_T(rot_z(0.1), np.array([90.0, 5.0, 0]))  # the back end moved the newest one
    poses[("r0", 8)] = poses[("r0", 8)] @ make_T(np.eye(3), np.array([0.005, 0, 0]))  # under tolerance
    assert m.set_poses(poses) == 1 and m.retransformed == before + 1
    a = m.anchors[("r0", 9)]
    assert np.allclose(a.world, a.points @ rot_z(0.1).T + np.array([90.0, 5.0, 0]), atol=1e-4)
    poses[("r0", 7)] = poses[("r0", 7)] @ make_T(rot_z(0.0005), np.zeros(3))  # turned under tolerance
    poses[("r0", 6)] = poses[("r0", 6)] @ make_T(rot_z(0.002), np.zeros(3))  # and over it
    m.add(("r1", 0), _cube(50, 1, 2.0))  # not placed yet: placed by its first pose
    poses[("r1", 0)] = np.eye(4)
    assert m.set_poses(poses) == 2 and m.anchors[("r1", 0)].T_shared_kf is not None
    assert np.allclose(m.anchors[("r0", 6)].T_shared_kf, poses[("r0", 6)])
    assert not np.allclose(m.anchors[("r0", 7)].T_shared_kf, poses[("r0", 7)])


def test_flagged_points_leave_the_map_and_far_points_never_enter():
    m = GlobalMap(GlobalMapParams(voxel_m=0.01, max_range_m=20.0))
    pts = np.array([[1.0, 0, 0], [2.0, 0, 0], [30.0, 0, 0]])
    m.add(("r0", 0), pts, np.eye(4))
    assert len(m.cloud()) == 2
    m.flag(("r0", 0), "motion", np.array([True, False]))
    assert np.allclose(m.cloud(), [[2.0, 0, 0]], atol=0.01)
    m.add(("r1", 0), pts)  # not yet placed (no loop to the reference): not in the map
    assert len(m.cloud()) == 1 and m.memory_bytes() > 0


def test_an_anchor_holds_its_points_to_half_a_centimetre_in_under_ten_bytes_a_point():
    """Issue 19: int16 centimetres, a label byte and a byte per removal rule; nothing kept transformed."""
    m = GlobalMap(GlobalMapParams(max_range_m=50.0))
    pts = _cube(20_000, 1, 90.0)
    labels = np.random.default_rng(2).integers(0, 4, len(pts)).astype(np.uint8)
    a, kept = m.add(("r0", 0), pts, make_T(rot_z(0.3), np.array([500.0, -20.0, 3.0])), labels)
    assert np.array_equal(a.labels, labels[kept]) and len(a.cm) == kept.sum()
    assert np.abs(a.points - pts[kept]).max() <= 0.005 + 1e-6
    m.flag(("r0", 0), "motion", np.zeros(len(a.cm), bool))
    m.flag(("r0", 0), "cross_robot", np.zeros(len(a.cm), bool))
    assert m.memory_bytes() / m.raw_points() <= 9.0
    assert np.allclose(a.world, pts[kept] @ rot_z(0.3).T + [500.0, -20.0, 3.0], atol=0.01)
