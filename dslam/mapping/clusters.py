"""Connected clusters of points on a voxel grid, a vote over each cluster, and low points that go with
the points around them.

Two points are connected when their voxels (cubes of ``cell_m``) touch, faces, edges or corners (the 26
neighbours), and a cluster is a connected component of that graph: what a segmentation of a scan into
objects gives, with no learning. The grid is sparse (only the occupied voxels, found by sorting), so a
keyframe's cloud of tens of thousands of points clusters in a millisecond or two.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

# the 13 neighbour offsets with (dx, dy, dz) > (0, 0, 0): each touching pair of voxels once
_HALF = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)
                  if (a, b, c) > (0, 0, 0)])


def voxel_clusters(points: np.ndarray, cell_m: float) -> tuple[np.ndarray, int]:
    """(cluster of each point (N,) int, number of clusters) for points (N, 3) in metres."""
    if len(points) == 0:
        return np.zeros(0, np.int64), 0
    k = np.floor(np.asarray(points, float) / cell_m).astype(np.int64)
    k -= k.min(axis=0) - 1  # a free voxel on every side: a neighbour's key never wraps onto another row
    dims = k.max(axis=0) + 2
    key = (k[:, 0] * dims[1] + k[:, 1]) * dims[2] + k[:, 2]
    voxels, voxel_of = np.unique(key, return_inverse=True)
    rows, cols = [], []
    for dx, dy, dz in _HALF:
        wanted = voxels + (dx * dims[1] + dy) * dims[2] + dz
        j = np.minimum(np.searchsorted(voxels, wanted), len(voxels) - 1)
        hit = voxels[j] == wanted
        rows.append(np.flatnonzero(hit))
        cols.append(j[hit])
    r, c = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(r), np.int8), (r, c)), shape=(len(voxels), len(voxels)))
    n, label = connected_components(graph, directed=False)
    return label[voxel_of], int(n)


def vote_by_cluster(points: np.ndarray, flags: np.ndarray, free: np.ndarray, occupied: np.ndarray,
                    cell_m: float, dynamic_share: float, static_share: float | None,
                    clusters: tuple[np.ndarray, int] | None = None,
                    keep_points: int | None = None) -> np.ndarray:
    """``flags`` (N,) bool decided again by each cluster's evidence as a whole (:func:`voxel_clusters`):
    of all the votes its points got (``free`` and ``occupied`` (N,) counts of the scans that saw each
    point's place free or occupied), a cluster with a share of free votes above ``dynamic_share`` is
    dynamic whole, its points without evidence of their own included; one below ``static_share`` (None:
    none) is static whole, its points' own flags cleared, but for those flagged points that touch one
    another in groups of at least ``keep_points`` (None: none kept), such as a car driving past a parked
    one, whose cluster it joins; the others keep their points' flags. ``clusters``:
    :func:`voxel_clusters` of ``points`` at ``cell_m``, if already known."""
    flags = np.asarray(flags, bool)
    cluster, n = voxel_clusters(points, cell_m) if clusters is None else clusters
    if n == 0:
        return flags.copy()
    f = np.bincount(cluster, weights=np.asarray(free, float), minlength=n)
    o = np.bincount(cluster, weights=np.asarray(occupied, float), minlength=n)
    votes = f + o
    share = np.divide(f, votes, out=np.zeros(n), where=votes > 0)
    out = flags | ((votes > 0) & (share > dynamic_share))[cluster]
    if static_share is not None:
        static = ((votes > 0) & (share < static_share))[cluster]
        if keep_points is not None:
            static[_flagged_groups(points, flags & static, cell_m, keep_points)] = False
        out &= ~static
    return out


def _flagged_groups(points: np.ndarray, flagged: np.ndarray, cell_m: float, min_points: int) -> np.ndarray:
    """Indices of the ``flagged`` (N,) bool points that form clusters of at least ``min_points`` among
    themselves (:func:`voxel_clusters` of the flagged points alone)."""
    idx = np.flatnonzero(flagged)
    group, n = voxel_clusters(points[idx], cell_m)
    return idx[(np.bincount(group, minlength=n) >= min_points)[group]] if n else idx[:0]


class Neighbourhood:
    """Which of the ``neighbours`` (M, 3) lie within ``radius_m`` of each of ``points`` (N, 3), both in
    one frame, in metres; found once so that many sets of the neighbours' flags can be asked of it
    (:meth:`follow`)."""

    def __init__(self, points: np.ndarray, neighbours: np.ndarray, radius_m: float):
        from scipy.spatial import cKDTree

        self.n, self.m = len(points), len(neighbours)
        if self.n == 0 or len(neighbours) == 0:
            self.point, self.neighbour = np.zeros(0, np.int64), np.zeros(0, np.int64)
            return
        near = cKDTree(neighbours).query_ball_point(points, radius_m)
        self.point = np.repeat(np.arange(self.n), [len(x) for x in near])
        self.neighbour = np.fromiter((j for x in near for j in x), np.int64, len(self.point))

    def follow(self, neighbour_flags: np.ndarray) -> np.ndarray:
        """(N,) bool: whether most of each point's neighbours are flagged (``neighbour_flags`` (M,) bool);
        a point with none near stays False."""
        if len(neighbour_flags) != self.m:
            raise ValueError(f"{len(neighbour_flags)} flags for {self.m} neighbours")
        near = np.bincount(self.point, minlength=self.n)
        flagged = np.bincount(self.point, weights=np.asarray(neighbour_flags, bool)[self.neighbour],
                              minlength=self.n)
        return (near > 0) & (2 * flagged > near)

