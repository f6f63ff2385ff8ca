"""Raster operations of grid merging in numpy: nearest-cell affine resampling, the taxicab distance
transform, a 3 x 3 dilation.

They replace ``scipy.ndimage`` (``affine_transform(order=0)``, ``distance_transform_cdt(metric="taxicab")``,
``binary_dilation``) with the same results, because importing ``scipy.ndimage`` costs a quarter of a second,
an eighth of ``dslam merge-grids`` as a whole command. Arrays are indexed (row, column); units are cells.
"""

from __future__ import annotations

import numpy as np


def resample_nearest(src: np.ndarray, M: np.ndarray, offset: np.ndarray, shape: tuple[int, int],
                     fill: int) -> np.ndarray:
    """``out[o] = src[round(M @ o + offset)]`` for every output index o = (row, col) of ``shape``, and
    ``fill`` where that input coordinate lies outside ``[0, n - 1]`` on either axis, halves rounded up (as
    ``scipy.ndimage.affine_transform`` with ``order=0, mode="constant"``)."""
    rows, cols = np.indices(shape, dtype=np.float64)
    r = M[0, 0] * rows + M[0, 1] * cols + offset[0]
    c = M[1, 0] * rows + M[1, 1] * cols + offset[1]
    n_r, n_c = src.shape
    inside = (r >= 0) & (r <= n_r - 1) & (c >= 0) & (c <= n_c - 1)
    ri = np.clip(np.floor(r + 0.5), 0, n_r - 1).astype(np.intp)
    ci = np.clip(np.floor(c + 0.5), 0, n_c - 1).astype(np.intp)
    out = src[ri, ci]
    out[~inside] = fill
    return out


def _taxicab_1d(d: np.ndarray, axis: int) -> np.ndarray:
    """min over k of d[k] + |i - k| along ``axis``: a forward and a backward running minimum."""
    n = d.shape[axis]
    shape = [1] * d.ndim
    shape[axis] = n
    i = np.arange(n, dtype=d.dtype).reshape(shape)
    fwd = np.minimum.accumulate(d - i, axis=axis) + i
    bwd = np.flip(np.minimum.accumulate(np.flip(d + i, axis), axis=axis), axis) - i
    return np.minimum(fwd, bwd)


def taxicab_distance(background: np.ndarray) -> np.ndarray:
    """Distance in cells (|d_row| + |d_col|) from each cell to the nearest cell where ``background`` is
    False (0 there). The L1 metric is separable: one 1D pass per axis is exact. Needs a False cell."""
    big = float(sum(background.shape))
    d = np.where(background, big, 0.0)
    return _taxicab_1d(_taxicab_1d(d, 0), 1)


def dilate3(mask: np.ndarray) -> np.ndarray:
    """``mask`` grown by one cell into its 8 neighbours (a 3 x 3 square structuring element)."""
    p = np.pad(mask, 1)
    n_r, n_c = mask.shape
    out = np.zeros_like(mask, dtype=bool)
    for dr in range(3):
        for dc in range(3):
            out |= p[dr:dr + n_r, dc:dc + n_c]
    return out
