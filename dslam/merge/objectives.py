"""Objectives of grid merging, each prepared once per map pair and then evaluated per transform.

- Overlap (Lee, eq. 3 and 5 of ``000``): occupied cells of B that land on occupied cells of A, as a share of
  B's occupied cells; Lee's Psi is its reciprocal. Cost: minus the share.
- Picture distance psi (Carpin et al., ``004``): for c in {occupied, free}, d(A, T B, c) + d(T B, A, c), where
  d(m1, m2, c) is the mean Manhattan distance from m1's c-cells to the nearest c-cell of m2. Linear time
  per evaluation: each map's Manhattan distance maps (Algorithm 5; scipy's taxicab distance transform)
  are built once, in the map's own frame, and looked up at the transformed cells (a rotation changes
  Manhattan distances slightly; that is the price of not rebuilding a distance map per transform).
  Cells of A that fall outside B take the distance to B's border plus B's distance map at the border.
- Acceptance index (Carpin 2008): agreement / (agreement + disagreement) over cells known in both maps.
  Cost: minus the index.

Large cell sets are subsampled (``max_points`` per class, evenly), so one evaluation costs well under a
millisecond on 300 x 450 maps.
"""

from __future__ import annotations

from enum import Enum

import numpy as np

from dslam.merge.grid import Cell, MapTransform, OccupancyGrid, check_pair
from dslam.merge.raster import taxicab_distance


class ObjectiveKind(str, Enum):
    OVERLAP = "overlap"
    PICTURE_DISTANCE = "picture_distance"
    ACCEPTANCE = "acceptance"


def _subsample(pts: np.ndarray, n: int) -> np.ndarray:
    return pts if len(pts) <= n else pts[np.linspace(0, len(pts) - 1, n).astype(int)]


def _lookup(grid: np.ndarray, pts: np.ndarray):
    """Values of ``grid`` at rounded points (x, y) and a mask of the points inside it."""
    h, w = grid.shape
    c = np.rint(pts[:, 0]).astype(np.int64)
    r = np.rint(pts[:, 1]).astype(np.int64)
    inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
    return grid[np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)], inside, r, c


def _outside_distance(r, c, shape) -> np.ndarray:
    h, w = shape
    return np.maximum(0, -r) + np.maximum(0, r - (h - 1)) + np.maximum(0, -c) + np.maximum(0, c - (w - 1))


class PairObjective:
    """``cost(T)`` for grid B placed in grid A's frame by T; lower is better."""

    def __init__(self, a: OccupancyGrid, b: OccupancyGrid,
                 kind: ObjectiveKind = ObjectiveKind.PICTURE_DISTANCE, max_points: int = 4000):
        check_pair(a, b)
        self.a, self.b, self.kind = a, b, kind
        self.evaluations = 0
        classes = (Cell.OCCUPIED, Cell.FREE)
        self.pts_a = {c: _subsample(a.points(c), max_points) for c in classes}
        self.pts_b = {c: _subsample(b.points(c), max_points) for c in classes}
        if kind is ObjectiveKind.PICTURE_DISTANCE:
            self.dmap_a = {c: self._dmap(a, c) for c in classes}
            self.dmap_b = {c: self._dmap(b, c) for c in classes}

    @staticmethod
    def _dmap(g: OccupancyGrid, c: Cell) -> np.ndarray:
        mask = g.cells == c
        if not mask.any():
            return np.full(g.shape, float(sum(g.shape)))
        return taxicab_distance(~mask).astype(np.float32)

    def __call__(self, T: MapTransform) -> float:
        self.evaluations += 1
        if self.kind is ObjectiveKind.OVERLAP:
            return -overlap_share(self.a, self.pts_b[Cell.OCCUPIED], T, self.b.centre)
        if self.kind is ObjectiveKind.ACCEPTANCE:
            return -acceptance_of_points(self.a, self.pts_b, T, self.b.centre)
        return self._psi(T)

    def _psi(self, T: MapTransform) -> float:
        inv = _inverse(T)
        total = 0.0
        for c in (Cell.OCCUPIED, Cell.FREE):
            for pts, dmap, other, S, c_from, c_to in (
                (self.pts_b[c], self.dmap_a[c], self.a, T, self.b.centre, self.a.centre),
                (self.pts_a[c], self.dmap_b[c], self.b, inv, self.a.centre, self.b.centre),
            ):
                if not len(pts):
                    continue
                moved = S.apply(pts, c_to, c_from)
                d, inside, r, col = _lookup(dmap, moved)
                total += float(np.mean(d + _outside_distance(r, col, other.shape)))
        return total


def _inverse(T: MapTransform) -> MapTransform:
    """T^-1 in the same centre convention (A's frame back to B's)."""
    c, s = np.cos(T.theta), np.sin(T.theta)
    t = -np.array([[c, s], [-s, c]]) @ np.array([T.dx, T.dy])
    return MapTransform(float(t[0]), float(t[1]), -T.theta)


def overlap_share(a: OccupancyGrid, occ_b: np.ndarray, T: MapTransform, c_b: np.ndarray) -> float:
    """Share of B's occupied points (already extracted) that land on A's occupied cells under T."""
    if not len(occ_b):
        return 0.0
    v, inside, _, _ = _lookup(a.cells, T.apply(occ_b, a.centre, c_b))
    return float(np.mean(inside & (v == Cell.OCCUPIED)))


def acceptance_of_points(a: OccupancyGrid, pts_b: dict, T: MapTransform, c_b: np.ndarray) -> float:
    agree = disagree = 0
    for c, other in ((Cell.OCCUPIED, Cell.FREE), (Cell.FREE, Cell.OCCUPIED)):
        v, inside, _, _ = _lookup(a.cells, T.apply(pts_b[c], a.centre, c_b))
        agree += int(np.sum(inside & (v == c)))
        disagree += int(np.sum(inside & (v == other)))
    return agree / (agree + disagree) if agree + disagree else 0.0


def acceptance_index(a: OccupancyGrid, b: OccupancyGrid, T: MapTransform) -> float:
    """agreement / (agreement + disagreement) over the cells of B known in A once B is placed by T."""
    pts = {c: b.points(c) for c in (Cell.OCCUPIED, Cell.FREE)}
    return acceptance_of_points(a, pts, T, b.centre)


def picture_distance(a: OccupancyGrid, b: OccupancyGrid, T: MapTransform) -> float:
    return PairObjective(a, b, ObjectiveKind.PICTURE_DISTANCE, max_points=10**9)(T)
