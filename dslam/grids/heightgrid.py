"""2.5D height grid of a submap, in the frame of its keyframe.

The grid is centred on the keyframe's LiDAR origin, axis-aligned with its x (forward) and y (left) axes;
cell (iy, ix) covers x in [(ix - nx/2) c, (ix - nx/2 + 1) c) and likewise for y, with c the cell size in
metres. Each cell holds the maximum height of its points above the local ground (metres, NaN where
unknown). The local ground is the lowest point within ``ground_window_cells`` around the cell.

Cells *seen free* (what dynamic point removal on the receiver needs) are cells observed with nothing
above ``free_height_m`` over the ground, or crossed by a ray of the keyframe's own scan lower than
``ray_free_below_m`` above the ground (a car standing there would have stopped it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.ndimage import minimum_filter


class GridParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    cell_m: float = Field(1.0, gt=0.05)
    size_x: int = Field(100, ge=4, le=1024, description="cells along x; extent = size_x * cell_m")
    size_y: int = Field(100, ge=4, le=1024)
    history_keyframes: int = Field(5, ge=1, description="the keyframe and its recent predecessors")
    ground_window_cells: int = Field(7, ge=1)
    free_height_m: float = Field(0.3, gt=0)
    ray_free_below_m: float = Field(2.0, gt=0)
    max_rays: int = Field(8000, ge=0, description="rays of the keyframe scan traced for free space")


@dataclass
class HeightGrid:
    heights: np.ndarray  # (ny, nx) float32, metres above local ground, NaN unknown
    free: np.ndarray  # (ny, nx) bool, seen free
    cell_m: float
    ground: np.ndarray | None = None  # (ny, nx) local ground z in the keyframe frame (not sent to peers)

    @property
    def shape(self) -> tuple[int, int]:
        return self.heights.shape

    def cell_of(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ix, iy, inside) for (N, 2) points in the keyframe frame."""
        return self.cell_of_rows(xy[:, 0], xy[:, 1])

    def cell_of_rows(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`cell_of` for points given as coordinate rows x, y (N,) each."""
        ny, nx = self.heights.shape
        ix = np.floor(x / self.cell_m + nx / 2).astype(int)
        iy = np.floor(y / self.cell_m + ny / 2).astype(int)
        inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        return ix, iy, inside

    def centres(self) -> np.ndarray:
        """(ny, nx, 2) cell centres in the keyframe frame."""
        ny, nx = self.heights.shape
        xs = (np.arange(nx) - nx / 2 + 0.5) * self.cell_m
        ys = (np.arange(ny) - ny / 2 + 0.5) * self.cell_m
        X, Y = np.meshgrid(xs, ys)
        return np.stack([X, Y], axis=-1)


def build_height_grid(
    points: np.ndarray, origin: np.ndarray, params: GridParams = GridParams(),
    ray_points: np.ndarray | None = None,
) -> HeightGrid:
    """Height grid of ``points`` (N, 3, keyframe frame); free space traced from ``origin`` (3,).

    ``points`` may stack the keyframe and its predecessors (already in the keyframe frame). Free space is
    traced along rays from ``origin`` to ``ray_points`` (default: ``points``), which should be the points
    seen from that origin, subsampled to ``max_rays``.
    """
    nx, ny, c = params.size_x, params.size_y, params.cell_m
    grid = HeightGrid(np.full((ny, nx), np.nan, np.float32), np.zeros((ny, nx), bool), c)
    if len(points) == 0:
        grid.ground = np.full((ny, nx), origin[2] - 1.73, np.float32)
        return grid
    ix, iy, inside = grid.cell_of(points[:, :2])
    flat = iy[inside] * nx + ix[inside]
    z = points[inside, 2]
    zmax = np.full(nx * ny, -np.inf)
    zmin = np.full(nx * ny, np.inf)
    np.maximum.at(zmax, flat, z)
    np.minimum.at(zmin, flat, z)
    zmax, zmin = zmax.reshape(ny, nx), zmin.reshape(ny, nx)
    ground = minimum_filter(zmin, size=params.ground_window_cells, mode="constant", cval=np.inf)
    fallback = (origin[2] - 1.73 if not np.isfinite(zmin).any()
                else float(np.percentile(zmin[np.isfinite(zmin)], 5)))
    ground = np.where(np.isfinite(ground), ground, fallback)
    known = np.isfinite(zmax)
    grid.ground = ground.astype(np.float32)
    grid.heights[known] = np.maximum(zmax[known] - ground[known], 0.0)
    grid.free[known] = grid.heights[known] < params.free_height_m
    _trace_free(grid, points if ray_points is None else ray_points, origin, ground, params)
    grid.free[known & (grid.heights >= params.free_height_m)] = False  # a ray over a hedge proves nothing
    return grid


def _trace_free(grid: HeightGrid, points: np.ndarray, origin: np.ndarray, ground: np.ndarray,
                p: GridParams) -> None:
    """Mark cells crossed low by rays from ``origin`` to (a subsample of) ``points`` as free.

    Rays ending in one cell cross the same cells; the lowest of them is the one that proves most, so one
    ray per end cell is traced, and only as far as the grid reaches."""
    if p.max_rays == 0 or len(points) == 0:
        return
    step = max(1, len(points) // p.max_rays)
    ends = points[::step]
    c = grid.cell_m
    cells = np.floor((ends[:, :2] - origin[:2]) / c).astype(np.int64)
    order = np.lexsort((ends[:, 2], cells[:, 1], cells[:, 0]))  # by cell, lowest first
    cells, ends = cells[order], ends[order]
    first = np.ones(len(ends), bool)
    first[1:] = np.any(cells[1:] != cells[:-1], axis=1)
    ends = ends[first]
    length = np.linalg.norm(ends[:, :2] - origin[:2], axis=1)
    reach = 0.5 * c * np.hypot(*grid.shape) + c  # from the centre to beyond a corner
    n_steps = int(np.ceil(min(length.max(), reach) / c))
    if n_steps < 2:
        return
    # Samples strictly before each ray's end cell, one per cell length.
    s = (np.arange(1, n_steps, dtype=np.float32)[None, :] * c
         / np.maximum(length[:, None], 1e-6)).astype(np.float32)
    valid = s < 1.0 - c / np.maximum(length[:, None], 1e-6)
    r, k = np.nonzero(valid)
    sv = s[r, k]
    # the samples origin + s (end - origin) in float32, a coordinate at a time from each ray's own
    # direction (the same numbers as on the (N, 3) rows gathered a sample each, at half the cost)
    o, d = origin.astype(np.float32), (ends - origin).astype(np.float32).T
    ix, iy, inside = grid.cell_of_rows(o[0] + sv * d[0][r], o[1] + sv * d[1][r])
    ix, iy, z = ix[inside], iy[inside], o[2] + sv[inside] * d[2][r[inside]]
    low = z - ground[iy, ix] < p.ray_free_below_m
    grid.free[iy[low], ix[low]] = True


def height_above_ground(grid: HeightGrid, points: np.ndarray) -> np.ndarray:
    """(N,) height of each point (keyframe frame) over the grid's local ground; +inf outside the grid."""
    if grid.ground is None:
        raise ValueError("this grid carries no ground (grids decoded from messages do not)")
    ix, iy, inside = grid.cell_of(points[:, :2])
    out = np.full(len(points), np.inf)
    out[inside] = points[inside, 2] - grid.ground[iy[inside], ix[inside]]
    return out


def heights_above_ground(grid: HeightGrid, points: np.ndarray) -> np.ndarray:
    """Points (N, 3) of the keyframe with z replaced by the height above the grid's local ground
    (points outside the grid are dropped)."""
    h = height_above_ground(grid, points)
    inside = np.isfinite(h)
    out = points[inside].copy()
    out[:, 2] = h[inside]
    return out
