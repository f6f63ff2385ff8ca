"""The global 2.5D height map, merged from every robot's keyframe height grids in the shared frame, and
the multi-robot rule of dynamic point removal (eq. 5 of Han et al. 2024).

Each grid is anchored to its keyframe like the point map (:mod:`dslam.mapping.global_map`): its known
cells' centres stay in the keyframe frame, and :meth:`GlobalHeightMap.raster` places them with the
current poses (planar: x, y and yaw of ``T_shared_kf``) into one raster of ``cell_m`` cells, keeping per
cell the highest obstacle seen and, per robot, whether that robot saw the cell free.

Eq. 5: a point survives only if every robot that surveyed its place saw it occupied, A(p) = prod_i A_i(p).
So a point recorded by one robot is cleared where another robot saw the place free. Only cells the other
robot *observed* empty count (ground returns and nothing above ``free_height_m``): a cell that a ray only
crossed, at up to 2 m over the ground, says nothing of a low bush under the ray or a canopy over it, and
the receiver can tell the two apart, since crossed-only cells carry no height. Cells within
``wall_margin_cells`` steps (4-neighbour) of an obstacle in the observing robot's own grid never count
either (a wall's cell half seen; the robot map sets ``mapping.free_margin_cells``), points near the ground
are never cleared, nor points higher than ``clear_below_m`` (an empty road seen from a car says little
about the tree crown over it). With ``seen_through`` (``mapping.free_seen_through``) an empty cell counts
only where the observer also saw the next cell outward from its keyframe's origin (:func:`seen_beyond`),
a sign that its rays went on past the cell. Where none did, they may have ended on something that
returned nothing (a glass front, a wall at grazing incidence) standing behind the ground they returned
from. The observer's own grids go through the same rules, so the free cells of a robot's exported
occupancy map are the ones eq. 5 trusts.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_dilation

from dslam.grids.heightgrid import HeightGrid

log = logging.getLogger(__name__)
MAX_RASTER_CELLS = 100_000_000  # 400 MB of float32: a map of 2.5 x 2.5 km at 0.25 m cells

AnchorKey = tuple[str, int]


@dataclass
class HeightRaster:
    heights: np.ndarray  # (H, W) float32, highest obstacle above ground (m), NaN unknown
    free_by: dict[str, np.ndarray]  # robot -> (H, W) bool, seen free by that robot
    origin_xy: np.ndarray  # shared-frame (x, y) of cell (0, 0)'s corner, metres
    cell_m: float

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(row, col, inside) of shared-frame points (N, 2); rows along y, columns along x."""
        col = np.floor((xy[:, 0] - self.origin_xy[0]) / self.cell_m).astype(np.int64)
        row = np.floor((xy[:, 1] - self.origin_xy[1]) / self.cell_m).astype(np.int64)
        h, w = self.heights.shape
        return row, col, (row >= 0) & (row < h) & (col >= 0) & (col < w)

    def free_by_others(self, robot: str) -> np.ndarray:
        others = [m for r, m in self.free_by.items() if r != robot]
        return np.logical_or.reduce(others) if others else np.zeros(self.heights.shape, bool)


@dataclass
class _GridAnchor:
    xy: np.ndarray  # (K, 2) known cell centres, keyframe frame
    heights: np.ndarray  # (K,)
    free: np.ndarray  # (K,) bool, usable as seen free
    T_shared_kf: np.ndarray | None = None


class GlobalHeightMap:
    def __init__(self, cell_m: float = 1.0, obstacle_m: float = 0.3, wall_margin_cells: int = 1,
                 seen_through: bool = False):
        self.cell_m, self.obstacle_m, self.margin = cell_m, obstacle_m, wall_margin_cells
        self.seen_through = seen_through
        self.anchors: dict[AnchorKey, _GridAnchor] = {}

    def add(self, key: AnchorKey, grid: HeightGrid, T_shared_kf: np.ndarray | None = None) -> None:
        known = np.isfinite(grid.heights)
        occupied = known & (grid.heights >= self.obstacle_m)
        near_wall = binary_dilation(occupied, iterations=self.margin) if self.margin else occupied
        usable = grid.free & known & ~near_wall  # observed empty, not merely crossed by a ray
        if self.seen_through:
            usable &= seen_beyond(grid)
        keep = known | usable
        xy = grid.centres()[keep]
        self.anchors[key] = _GridAnchor(xy, np.where(known, grid.heights, np.nan)[keep], usable[keep],
                                        T_shared_kf)

    def set_poses(self, poses: dict[AnchorKey, np.ndarray]) -> None:
        for key, T in poses.items():
            if key in self.anchors and T is not None:
                self.anchors[key].T_shared_kf = T

    def raster(self) -> HeightRaster | None:
        placed = [(k, a) for k, a in self.anchors.items() if a.T_shared_kf is not None and len(a.xy)]
        if not placed:
            return None
        world = []
        for _, a in placed:
            T = a.T_shared_kf
            yaw = np.arctan2(T[1, 0], T[0, 0])
            c, s = np.cos(yaw), np.sin(yaw)
            world.append(a.xy @ np.array([[c, s], [-s, c]]) + T[:2, 3])
        allxy = np.vstack(world)
        origin = np.floor(allxy.min(axis=0) / self.cell_m) * self.cell_m - self.cell_m
        size = np.ceil((allxy.max(axis=0) - origin) / self.cell_m).astype(int) + 2
        if size[0] * size[1] > MAX_RASTER_CELLS:  # poses spread absurdly far: no raster, the map stays
            log.warning("height raster of %d x %d cells exceeds %d: not built", size[0], size[1],
                        MAX_RASTER_CELLS)
            return None
        out = HeightRaster(np.full((size[1], size[0]), -np.inf, np.float32), {}, origin, self.cell_m)
        for (key, a), xy in zip(placed, world):
            row, col, _ = out.cells(xy)
            h = np.where(np.isfinite(a.heights), a.heights, -np.inf)
            np.maximum.at(out.heights, (row, col), h.astype(np.float32))
            free = out.free_by.setdefault(key[0], np.zeros(out.heights.shape, bool))
            free[row[a.free], col[a.free]] = True
        out.heights[~np.isfinite(out.heights)] = np.nan
        return out


def seen_beyond(grid: HeightGrid) -> np.ndarray:
    """(ny, nx) bool: cells whose next cell outward is inside the grid and was seen (a return of the
    stacked keyframes landed there, or a ray of the keyframe's own scan crossed it low: known or free).
    The next cell outward is the first one that the line from the grid's origin (the keyframe's LiDAR)
    through the cell's centre enters after leaving the cell: the neighbour along the axis the line runs
    closer to, the diagonal one where it runs through the corner. The cell at the origin (odd grids) has
    no outward direction and counts as seen through."""
    ny, nx = grid.shape
    centres = grid.centres()
    x, y = centres[..., 0], centres[..., 1]
    step_x = np.where(np.abs(x) >= np.abs(y), np.sign(x), 0).astype(np.int64)
    step_y = np.where(np.abs(y) >= np.abs(x), np.sign(y), 0).astype(np.int64)
    iy, ix = np.indices((ny, nx))
    jx, jy = ix + step_x, iy + step_y
    inside = (jx >= 0) & (jx < nx) & (jy >= 0) & (jy < ny)
    seen = np.isfinite(grid.heights) | grid.free
    out = np.zeros((ny, nx), bool)
    out[inside] = seen[jy[inside], jx[inside]]
    return out | ((step_x == 0) & (step_y == 0))


def cleared_by_others(raster: HeightRaster, robot: str, points_shared: np.ndarray,
                      may_clear: np.ndarray) -> np.ndarray:
    """(N,) bool: points of ``robot`` (shared frame) in cells another robot saw free (eq. 5);
    ``may_clear`` (N,) excludes points near the ground."""
    row, col, inside = raster.cells(points_shared[:, :2])
    free = raster.free_by_others(robot)
    out = np.zeros(len(points_shared), bool)
    out[inside] = free[row[inside], col[inside]]
    return out & may_clear
