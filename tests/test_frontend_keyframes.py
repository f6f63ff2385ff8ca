import numpy as np

from dslam.core.geometry import make_T, rot_z
from dslam.frontend.keyframes import KeyframeParams, KeyframeSelector, _stable_order, voxel_downsample
from tests.helpers import straight_trajectory

PTS = np.random.default_rng(0).uniform(-10, 10, (500, 3))


def test_keyframe_every_distance():
    sel = KeyframeSelector(KeyframeParams(distance_m=4.0, rotation_deg=20.0))
    for i, T in enumerate(straight_trajectory(40, 0.5)):
        sel.offer(i, 0.1 * i, T, PTS)
    assert [k.frame_index for k in sel.keyframes] == [0, 8, 16, 24, 32]
    assert [k.id for k in sel.keyframes] == [0, 1, 2, 3, 4]


def test_keyframe_on_rotation_in_place():
    sel = KeyframeSelector(KeyframeParams(distance_m=4.0, rotation_deg=20.0))
    for i in range(13):
        sel.offer(i, 0.1 * i, make_T(rot_z(np.deg2rad(5.5 * i))), PTS)
    assert [k.frame_index for k in sel.keyframes] == [0, 4, 8, 12]


def test_keyframe_cloud_is_downsampled_and_keeps_labels():
    labels = (PTS[:, 0] > 0).astype(np.uint8)
    sel = KeyframeSelector(KeyframeParams(voxel_m=2.0))
    kf = sel.offer(0, 0.0, np.eye(4), PTS, labels)
    assert len(kf.cloud) < len(PTS) and len(kf.labels) == len(kf.cloud)
    # a voxel of x > 0 points keeps label 1 (voxels do not straddle x = 0 at 2 m size)
    assert np.all(kf.labels[kf.cloud[:, 0] > 0.1] == 1) and np.all(kf.labels[kf.cloud[:, 0] < -0.1] == 0)
    assert sel.offer(1, 0.1, make_T(t=np.array([10.0, 0, 0])), np.zeros((0, 3))) is None
    down, none = voxel_downsample(PTS, 1.0)
    assert none is None and len(down) <= len(PTS)


def test_the_voxel_filter_gives_open3d_s_points_and_first_labels():
    """Issue 19: the numpy filter against open3d's ``voxel_down_sample_and_trace`` (same grid: from the
    cloud's minimum corner), point for point once both are sorted."""
    import open3d as o3d

    rng = np.random.default_rng(4)
    pts = np.concatenate([rng.uniform(-40, 40, (3000, 3)) * [1, 1, 0.05], rng.normal(0, 5, (3000, 3))])
    labels = rng.integers(0, 4, len(pts)).astype(np.uint8)
    down, lab = voxel_downsample(pts, 0.5, labels)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    ref, _, idx = pc.voxel_down_sample_and_trace(0.5, pc.get_min_bound(), pc.get_max_bound())
    ref_pts, ref_lab = np.asarray(ref.points), labels[[ix[0] for ix in idx]]
    a, b = np.lexsort(down.T), np.lexsort(ref_pts.T)
    assert np.allclose(down[a], ref_pts[b], atol=1e-9) and np.array_equal(lab[a], ref_lab[b])


def test_the_voxel_order_is_the_stable_sort_of_the_keys():
    key = np.random.default_rng(4).integers(0, 50, 5000)  # many points a voxel
    assert np.array_equal(_stable_order(key, 50), np.argsort(key, kind="stable"))
    big = np.random.default_rng(5).integers(0, 2**60, 5000)  # key * n + index would overflow int64
    big[::2] = big[1::2]  # ties, whose order only a stable sort keeps
    assert np.array_equal(_stable_order(big, 2**60), np.argsort(big, kind="stable"))
