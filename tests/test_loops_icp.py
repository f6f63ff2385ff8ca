import numpy as np

from dslam.core.geometry import inv, se2_to_T, transform_points
from dslam.grids.heightgrid import GridParams, build_height_grid
from dslam.loops.icp import IcpParams, refine, target_cloud
from tests.helpers import box_scene, grid_seen_from


def test_icp_recovers_a_known_perturbation():
    scene = box_scene(2)
    T_true = se2_to_T(3.0, -1.5, 0.4)
    query = grid_seen_from(scene, T_true)
    local = scene[np.linalg.norm(scene[:, :2], axis=1) < 50]
    target = build_height_grid(local, np.zeros(3), GridParams(max_rays=0))
    guess = np.array([3.0 + 0.8, -1.5 - 0.6, 0.4 + np.deg2rad(3.0)])
    r = refine(query, target_cloud(target, local), guess)
    assert r.converged and r.fitness > 0.5
    assert np.hypot(r.xyyaw[0] - 3.0, r.xyyaw[1] + 1.5) < 0.15
    assert abs(np.rad2deg(r.xyyaw[2] - 0.4)) < 0.3


def test_icp_on_grid_columns_and_an_empty_grid():
    scene = box_scene(3)
    a = grid_seen_from(scene, np.eye(4))
    b = grid_seen_from(scene, se2_to_T(1.0, 0.0, 0.1))
    r = refine(b, a, np.array([1.5, 0.3, 0.05]))
    assert r.converged and np.hypot(r.xyyaw[0] - 1.0, r.xyyaw[1]) < 0.4
    empty = build_height_grid(np.zeros((0, 3)), np.zeros(3), GridParams())
    assert not refine(empty, a, np.zeros(3)).converged


def test_target_cloud_uses_heights_above_ground():
    scene = box_scene(4)
    T = se2_to_T(0.0, 0.0, 0.0)
    T[2, 3] = 5.0  # the keyframe 5 m higher: heights above ground must not change
    local = transform_points(inv(T), scene)
    local = local[np.linalg.norm(local[:, :2], axis=1) < 50]
    grid = build_height_grid(local, np.zeros(3), GridParams(max_rays=0))
    pts = np.asarray(target_cloud(grid, local, IcpParams()).points)
    assert pts[:, 2].min() >= 0.5 - 1e-6 and pts[:, 2].max() <= 8.0 + 1e-6


def test_each_scale_stops_once_it_no_longer_changes():
    scene = box_scene(2)
    T_true = se2_to_T(3.0, -1.5, 0.4)
    query = grid_seen_from(scene, T_true)
    local = scene[np.linalg.norm(scene[:, :2], axis=1) < 50]
    target = target_cloud(build_height_grid(local, np.zeros(3), GridParams(max_rays=0)), local)
    guess = np.array([3.0 + 0.8, -1.5 - 0.6, 0.4 + np.deg2rad(3.0)])
    err = {}
    for change in (0.0, 1e-4, 0.5):  # 0: every iteration; 0.5: stops after the first
        r = refine(query, target, guess, IcpParams(min_change=change))
        err[change] = np.hypot(r.xyyaw[0] - 3.0, r.xyyaw[1] + 1.5)
    assert abs(err[1e-4] - err[0.0]) < 0.01 and err[1e-4] < 0.15  # the default stops where it had arrived
    assert err[0.5] > err[0.0] + 0.05  # stopping on large changes stops short
