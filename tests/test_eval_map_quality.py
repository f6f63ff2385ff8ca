import numpy as np
import open3d as o3d

from dslam.core.geometry import align_xyz_yaw, rot_z
from dslam.eval.map_quality import landmark_test, nearest_surfaces, surface_distances


def test_surface_distance_to_a_mesh():
    box = o3d.geometry.TriangleMesh.create_box(2, 2, 2)
    pts = np.array([[1.0, 1.0, 2.5], [3.0, 1.0, 1.0], [1.0, 1.0, 1.9]])
    d = surface_distances(pts, np.asarray(box.vertices), np.asarray(box.triangles))
    assert np.allclose(d, [0.5, 1.0, 0.1], atol=1e-5)


def test_nearest_surfaces_name_the_kind_of_the_nearest_triangle():
    """Two boxes of different kinds: each point gets its distance and the kind of the box it lies by."""
    from types import SimpleNamespace

    a, b = o3d.geometry.TriangleMesh.create_box(2, 2, 2), o3d.geometry.TriangleMesh.create_box(2, 2, 2)
    b.translate([10.0, 0.0, 0.0])
    vertices = np.vstack([np.asarray(a.vertices), np.asarray(b.vertices)])
    triangles = np.vstack([np.asarray(a.triangles), np.asarray(b.triangles) + len(a.vertices)])
    kinds = np.r_[np.full(len(a.triangles), 3), np.full(len(b.triangles), 7)]
    world = SimpleNamespace(vertices=vertices, triangles=triangles, kinds=kinds)
    d, kind = nearest_surfaces(np.array([[1.0, 1.0, 2.5], [11.0, 1.0, 2.2]]), world)
    assert np.allclose(d, [0.5, 0.2], atol=1e-5) and kind.tolist() == [3, 7]


def test_landmark_pairs_measure_the_map_against_truth():
    rng = np.random.default_rng(0)
    poles = np.array([[0, 0, 0], [100, 0, 0], [0, 80, 0], [60, 60, 0.0], [30, -40, 0]], float)
    def columns(bases):
        return np.vstack([b + np.c_[rng.normal(0, 0.05, (40, 2)), rng.uniform(0, 3.5, 40)] for b in bases])
    exact = landmark_test(columns(poles), poles, pairs=2)
    assert len(exact["pairs"]) == 2 and exact["mean_error_m"] < 0.05
    stretched = poles.copy()
    stretched[:, 0] *= 1.01  # a map 1 % too long in x
    off = landmark_test(columns(stretched), poles, pairs=2)
    assert off["mean_error_m"] > 0.3


def test_four_dof_alignment_is_determined_on_a_straight_line():
    est = np.c_[np.linspace(0, 50, 60), np.zeros(60), np.zeros(60)]
    gt = est @ rot_z(0.4).T + np.array([5.0, -3.0, 1.0])
    T = align_xyz_yaw(est, gt)
    assert np.allclose(T[:3, :3], rot_z(0.4), atol=1e-9) and np.allclose(T[:3, 3], [5, -3, 1], atol=1e-9)
