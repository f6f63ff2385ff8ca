import numpy as np
import pytest

from dslam.grids.ground import GroundMethod, GroundParams, ground_heights, height_over, local_ground
from dslam.grids.heightgrid import GridParams, build_height_grid, height_above_ground

P = GridParams(cell_m=1.0, size_x=60, size_y=60, max_rays=0)
SENSOR_Z = 1.73


def _lattice(grade: float = 0.0, step: float = 0.25, half: float = 25.0) -> np.ndarray:
    """Ground points (keyframe frame) on a lattice, rising ``grade`` metres per metre along x."""
    g = np.arange(-half, half, step) + step / 2
    X, Y = np.meshgrid(g, g)
    return np.c_[X.ravel(), Y.ravel(), grade * X.ravel() - SENSOR_Z]


def _box(x0: float, y0: float, size=(4.4, 1.8, 1.0), clearance: float = 0.3) -> np.ndarray:
    """The side facing -y of a car-like box standing ``clearance`` over flat ground, and its roof."""
    xs = np.arange(x0, x0 + size[0], 0.1)
    zs = np.arange(clearance, clearance + size[2], 0.1) - SENSOR_Z
    X, Z = np.meshgrid(xs, zs)
    side = np.c_[X.ravel(), np.full(X.size, y0), Z.ravel()]
    R, Ry = np.meshgrid(xs, np.arange(y0, y0 + size[1], 0.1))
    roof = np.c_[R.ravel(), Ry.ravel(), np.full(R.size, clearance + size[2] - SENSOR_Z)]
    return np.vstack([side, roof])


def test_a_slope_is_its_own_ground_where_the_lowest_return_lies_below_it():
    pts = _lattice(grade=0.06)
    grid = build_height_grid(pts, np.zeros(3), P)
    ground = local_ground(pts, grid)
    h_new = height_over(ground, grid, pts)
    h_old = height_above_ground(grid, pts)
    inner = np.abs(pts[:, :2]).max(axis=1) < 20
    # the window's lowest return lies 3 cells down the slope: 0.18-0.2 m below the surface
    assert np.median(h_old[inner]) > 0.15
    assert np.abs(h_new[inner]).max() < 0.05


def test_the_side_of_a_car_is_not_ground_and_keeps_its_height():
    ground_pts = _lattice()
    car = _box(8.0, -3.0)
    pts = np.vstack([ground_pts[~((ground_pts[:, 0] > 8) & (ground_pts[:, 0] < 12.4) & (ground_pts[:, 1] > -3)
                                  & (ground_pts[:, 1] < -1.2))], car])
    grid = build_height_grid(pts, np.zeros(3), P)
    h = height_over(local_ground(pts, grid), grid, car)
    assert h.min() > 0.27  # its lowest points 0.3 m up: all above a 0.3 m guard's noise
    assert np.allclose(np.sort(h)[-1], 1.3, atol=0.05)


def test_a_few_returns_below_the_surface_do_not_pull_the_ground_down():
    """100 returns a cell, 3 of each cell's 0.5 m below the surface (under the 5 % quantile): the ground
    stays on the surface; with the lowest return (quantile 0) every cell would sink with its strays."""
    pts = _lattice(step=0.1, half=15.0)
    rng = np.random.default_rng(0)
    cell = np.floor(pts[:, :2]).astype(int)
    _, first = np.unique(cell, axis=0, return_index=True)
    stray = np.vstack([pts[first + k] for k in (0, 1, 2)]) - [0, 0, 0.5]
    cloud = np.vstack([pts, stray])[rng.permutation(len(pts) + len(stray))]
    grid = build_height_grid(cloud, np.zeros(3), P)
    h = height_over(local_ground(cloud, grid), grid, pts)
    assert np.percentile(np.abs(h), 99) < 0.02
    lowest = height_over(local_ground(cloud, grid, GroundParams(low_quantile=0.0)), grid, pts)
    assert np.median(lowest) > 0.4


def test_a_kerb_and_the_verge_behind_it_are_their_own_ground():
    pts = _lattice()
    pts[pts[:, 1] > 4, 2] += 0.15  # a kerb at y = 4 m
    grid = build_height_grid(pts, np.zeros(3), P)
    h = height_over(local_ground(pts, grid), grid, pts)
    assert np.abs(h[np.abs(pts[:, 0]) < 20]).max() < 0.02


def test_no_points_put_the_ground_a_sensor_height_down_and_outside_is_infinite():
    grid = build_height_grid(np.zeros((0, 3)), np.zeros(3), P)
    ground = local_ground(np.zeros((0, 3)), grid, sensor_height_m=2.0)
    assert ground.shape == grid.shape and np.all(ground == -2.0)
    h = height_over(ground, grid, np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0]]))
    assert h[0] == pytest.approx(2.0) and np.isinf(h[1])


def test_a_subsample_of_many_points_gives_the_same_ground():
    pts = _lattice(grade=0.03, step=0.1)
    grid = build_height_grid(pts, np.zeros(3), P)
    full = local_ground(pts, grid, GroundParams(max_points=len(pts)))
    sub = local_ground(pts, grid, GroundParams(max_points=20_000))
    assert np.abs(full - sub).max() < 0.01


@pytest.mark.parametrize("bad", [{"low_quantile": 0.5}, {"flat_m": 0.0}, {"window_cells": 0}, {"step_m": -1}])
def test_bad_parameters_are_refused(bad):
    with pytest.raises(ValueError):
        GroundParams(**bad)


def test_ground_heights_follow_the_method():
    pts = _lattice(grade=0.06)
    grid = build_height_grid(pts, np.zeros(3), P)
    flat = ground_heights(pts, grid, pts)
    lowest = ground_heights(pts, grid, pts, GroundParams(method=GroundMethod.LOWEST_RETURN))
    assert np.array_equal(lowest, height_above_ground(grid, pts))
    assert np.array_equal(flat, height_over(local_ground(pts, grid), grid, pts))
    assert np.median(lowest) > np.median(flat) + 0.1
