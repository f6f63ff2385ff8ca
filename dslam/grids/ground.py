"""The local ground under a keyframe's points, for the map's ground guards (dynamic point removal).

The 2.5D grid's own ground (:func:`dslam.grids.heightgrid.build_height_grid`) is the lowest return
within ``ground_window_cells`` around each cell: cheap, and never above the ground. But it is lower than
the ground wherever the window reaches lower: down a slope, over a kerb, into a verge below the road.
Under ``realism: kitti`` on simulated KITTI-08 it put 2.3 % (frames 1000-1300) and 40.6 % (100-400, a
hillside) of the road's points above the 0.3 m guard, and 51 % and 62 % of the verge's: there the guard
did not hold, and the road joined the passing cars' clusters.

Here each cell is judged on its own points first. A cell is *ground-like* when its low height (the
``low_quantile`` of its heights: robust to the odd return below the surface in a cell of 21 points or
more, its lowest return in a sparser one) lies within ``step_m`` of the lowest cell in the window around
it and the cell is flat (its ``1 - low_quantile`` height within ``flat_m`` of the low one): a cell of
road, verge or driveway, not the side of a car or a hedge. A ground-like cell's ground is its own low
height. Any other cell takes the mean of the ground-like cells in the window (the road around a car),
and a window without any takes the lowest cell's low height, as the grid takes its lowest return. On the
same frames 0.3 % and 0.9 % of the road's points and 9 % and 11 % of the verge's lie above the map's
0.2 m guard (``experiments/dynamic_removal.py``'s last column; docs/map.md).

Frames and units: the keyframe frame (metres, z up), the grid's cell layout (centred on the origin).
"""

from __future__ import annotations

from enum import Enum

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.ndimage import minimum_filter, uniform_filter

from dslam.grids.heightgrid import HeightGrid, height_above_ground


class GroundMethod(str, Enum):
    FLAT_CELLS = "flat_cells"  # ground-like cells keep their own low height (this module)
    LOWEST_RETURN = "lowest_return"  # the 2.5D grid's own ground, the lowest return in the window


class GroundParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    method: GroundMethod = GroundMethod.FLAT_CELLS
    window_cells: int = Field(7, ge=1, description="cells across the window a cell's ground is judged in")
    low_quantile: float = Field(0.05, ge=0, lt=0.5, description="a cell's low height: this quantile of its "
                                "points' heights")
    step_m: float = Field(0.5, ge=0, description="a ground-like cell lies at most this above the window's "
                          "lowest")
    flat_m: float = Field(0.3, gt=0, description="... and its points span at most this in height")
    max_points: int = Field(100_000, ge=1000, description="points used (an even subsample of more)")


def _cell_quantiles(flat: np.ndarray, z: np.ndarray, n_cells: int, q: float) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) per cell: the ``q`` and ``1 - q`` quantiles of the heights ``z`` of the points in each
    flat cell index (the ranks floor(q (n - 1)) and n - 1 minus it: numpy's "lower" and "higher"
    methods); +inf / -inf in empty cells. Heights must be finite."""
    z0 = float(z.min())
    order = np.argsort(flat * (float(z.max()) - z0 + 1.0) + (z - z0))  # by cell, then height: one sort key
    flat, z = flat[order], z[order]
    starts = np.flatnonzero(np.r_[True, flat[1:] != flat[:-1]])
    counts = np.diff(np.r_[starts, len(flat)])
    k = np.floor(q * (counts - 1)).astype(np.int64)
    low, high = np.full(n_cells, np.inf), np.full(n_cells, -np.inf)
    low[flat[starts]] = z[starts + k]
    high[flat[starts]] = z[starts + counts - 1 - k]
    return low, high


def local_ground(points: np.ndarray, grid: HeightGrid, params: GroundParams = GroundParams(),
                 sensor_height_m: float = 1.73) -> np.ndarray:
    """(ny, nx) ground height (keyframe frame, metres) in ``grid``'s cells, from ``points`` (N, 3, the
    keyframe frame: the keyframe and its predecessors, as the grid was built from). Without any point,
    the ground lies ``sensor_height_m`` below the origin."""
    ny, nx = grid.shape
    step = max(1, -(-len(points) // params.max_points))
    pts = np.asarray(points, float)[::step]
    pts = pts[np.isfinite(pts).all(axis=1)]  # a NaN height would scramble the sort by cell and height
    ix, iy, inside = grid.cell_of(pts[:, :2]) if len(pts) else (None, None, np.zeros(0, bool))
    if not inside.any():
        return np.full((ny, nx), -sensor_height_m)
    low, high = _cell_quantiles((iy * nx + ix)[inside], pts[inside, 2], nx * ny, params.low_quantile)
    low, high = low.reshape(ny, nx), high.reshape(ny, nx)
    w = params.window_cells
    lowest = minimum_filter(low, size=w, mode="constant", cval=np.inf)
    like = np.isfinite(low) & (low <= lowest + params.step_m) & (high - low <= params.flat_m)
    total = uniform_filter(np.where(like, low, 0.0), size=w, mode="constant")
    count = uniform_filter(like.astype(float), size=w, mode="constant")
    around = np.where(count > 0.5 / w**2, total / np.maximum(count, 1e-12), np.inf)
    ground = np.where(like, low, np.where(np.isfinite(around), around, lowest))
    fallback = float(np.percentile(low[np.isfinite(low)], 5))
    return np.where(np.isfinite(ground), ground, fallback)


def height_over(ground: np.ndarray, grid: HeightGrid, points: np.ndarray) -> np.ndarray:
    """(N,) height of each point (keyframe frame) over ``ground`` (:func:`local_ground`, ``grid``'s
    cells); +inf outside the grid."""
    ix, iy, inside = grid.cell_of(points[:, :2])
    out = np.full(len(points), np.inf)
    out[inside] = points[inside, 2] - ground[iy[inside], ix[inside]]
    return out


def ground_heights(points: np.ndarray, grid: HeightGrid, stacked: np.ndarray,
                   params: GroundParams = GroundParams(), sensor_height_m: float = 1.73) -> np.ndarray:
    """(N,) heights of ``points`` (keyframe frame) over the local ground by ``params.method``: of the
    stacked cloud ``stacked`` the grid was built from, or the grid's own; +inf outside the grid."""
    if params.method is GroundMethod.LOWEST_RETURN:
        return height_above_ground(grid, points)
    return height_over(local_ground(stacked, grid, params, sensor_height_m), grid, points)
