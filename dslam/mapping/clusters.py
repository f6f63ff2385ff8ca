"""Connected clusters of points on a voxel grid, and a vote over each cluster.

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


def promote_by_cluster(points: np.ndarray, flags: np.ndarray, cell_m: float, share: float) -> np.ndarray:
    """``flags`` (N,) bool extended to every point of a cluster (:func:`voxel_clusters`) in which at least
    ``share`` of the points are flagged: an object most of whose points are called dynamic is dynamic as
    a whole, its points without evidence of their own included."""
    cluster, n = voxel_clusters(points, cell_m)
    if n == 0:
        return np.asarray(flags, bool).copy()
    size = np.bincount(cluster, minlength=n)
    flagged = np.bincount(cluster, weights=np.asarray(flags, float), minlength=n)
    return np.asarray(flags, bool) | (flagged >= share * size)[cluster]
