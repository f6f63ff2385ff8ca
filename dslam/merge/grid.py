"""Occupancy grids and the rigid transforms between them.

A :class:`OccupancyGrid` holds one state per cell (``UNKNOWN``, ``FREE``, ``OCCUPIED``; int8) and the cell
size in metres. Cell (row, col) has map coordinates (x, y) = (col, row), in cells.

A :class:`MapTransform` (dx, dy, theta; cells and radians) places grid B in grid A's frame, about the two
grids' centres: p_A = R(theta) (p_B - c_B) + c_A + (dx, dy). The identity lays B's centre on A's.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from dslam.core.errors import DataError
from dslam.merge.raster import resample_nearest


class Cell(IntEnum):
    UNKNOWN = 0
    FREE = 1
    OCCUPIED = 2


@dataclass
class OccupancyGrid:
    cells: np.ndarray  # (H, W) int8 of Cell values
    resolution_m: float = 0.05

    def __post_init__(self):
        self.cells = np.asarray(self.cells, np.int8)
        if self.cells.ndim != 2 or min(self.cells.shape) < 2:
            raise DataError("an occupancy grid must be a 2D array of at least 2 x 2 cells, "
                            f"got {self.cells.shape}")
        if not np.isin(self.cells, (Cell.UNKNOWN, Cell.FREE, Cell.OCCUPIED)).all():
            raise DataError("occupancy grid cells must be UNKNOWN (0), FREE (1) or OCCUPIED (2)")

    @property
    def shape(self) -> tuple[int, int]:
        return self.cells.shape

    @property
    def centre(self) -> np.ndarray:
        h, w = self.cells.shape
        return np.array([(w - 1) / 2, (h - 1) / 2])

    def points(self, state: Cell) -> np.ndarray:
        """(K, 2) float (x, y) of the cells in ``state``."""
        r, c = np.nonzero(self.cells == state)
        return np.c_[c, r].astype(float)

    @property
    def occupied(self) -> np.ndarray:
        return self.cells == Cell.OCCUPIED

    @property
    def free(self) -> np.ndarray:
        return self.cells == Cell.FREE

    def is_empty(self) -> bool:
        return not self.occupied.any()


def check_pair(a: OccupancyGrid, b: OccupancyGrid) -> None:
    """Both grids must have the same cell size and something to match."""
    if abs(a.resolution_m - b.resolution_m) > 1e-9 * max(a.resolution_m, b.resolution_m):
        raise DataError(f"the maps have different resolutions ({a.resolution_m} and {b.resolution_m} "
                        "m per cell); resample one first")
    for name, g in (("first", a), ("second", b)):
        if g.is_empty():
            raise DataError(f"the {name} map has no occupied cell: nothing to match")


@dataclass(frozen=True)
class MapTransform:
    dx: float = 0.0
    dy: float = 0.0
    theta: float = 0.0

    def as_array(self) -> np.ndarray:
        return np.array([self.dx, self.dy, self.theta])

    @staticmethod
    def of(v) -> MapTransform:
        return MapTransform(float(v[0]), float(v[1]), float(wrap(v[2])))

    def apply(self, pts_b: np.ndarray, c_a: np.ndarray, c_b: np.ndarray) -> np.ndarray:
        """Points (K, 2) of B's frame into A's frame."""
        c, s = np.cos(self.theta), np.sin(self.theta)
        R = np.array([[c, -s], [s, c]])
        return (pts_b - c_b) @ R.T + c_a + np.array([self.dx, self.dy])

    def error_to(self, other: MapTransform) -> tuple[float, float]:
        """(translation error in cells, rotation error in radians)."""
        return float(np.hypot(self.dx - other.dx, self.dy - other.dy)), abs(wrap(self.theta - other.theta))


def wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def warp(b: OccupancyGrid, T: MapTransform, shape: tuple[int, int], c_a: np.ndarray) -> OccupancyGrid:
    """Grid B resampled into a grid of ``shape`` in A's frame (nearest cell; outside B is unknown)."""
    c, s = np.cos(T.theta), np.sin(T.theta)
    R = np.array([[c, -s], [s, c]])
    # output (x, y) -> input (x, y): p_B = R^T (p_A - c_A - t) + c_B; the resampling works in (row, col)
    M_xy = R.T
    off_xy = b.centre - R.T @ (c_a + np.array([T.dx, T.dy]))
    out = resample_nearest(b.cells, M_xy[::-1, ::-1], off_xy[::-1], shape, int(Cell.UNKNOWN))
    return OccupancyGrid(out.astype(np.int8), b.resolution_m)
