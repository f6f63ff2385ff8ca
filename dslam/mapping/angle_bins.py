"""Elevation and azimuth bins of points, as the range image's arcsin / arctan2 formulas give them, by
lookup tables.

A range image puts a point in the pixel ``floor((degrees(arcsin(z / r)) - e0) / step_el)``,
``floor(azimuth_deg / step_az)`` (azimuth in [0, 360), the 360th degree folded to column 0). The two
transcendental functions were two thirds of that cost on a scan (issue 19). Both bins are monotone
functions of a cheap coordinate: the elevation bin of ``q = z / r``, the azimuth bin of the *pseudo-angle*
``p = y / (|x| + |y|)`` for ``x >= 0`` and ``2 - y / (|x| + |y|)`` otherwise (-1 to 3, increasing with
the angle from -90 to 270 degrees, no trigonometry). Each coordinate's range is cut into ``2**16`` or
``2**17`` buckets; a bucket whose two ends (widened by ``PAD``) fall in one bin maps to it, and the few
points in a bucket that holds a bin edge (under 1 %), at the ends of the range or not finite, take the
formula itself. So every point gets exactly the formula's bin, not an approximation of it
(``tests/test_mapping_angle_bins.py`` compares both on edges, axes and millions of random points).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

PAD = 1e-9  # a bucket counts as one bin only if the bin is the same this far beyond both its ends


def elevation_bins_exact(q: np.ndarray, e0_deg: float, step_deg: float) -> np.ndarray:
    """The formula: elevation bin (int64) of ``q = z / r`` (sine of the elevation, clipped to [-1, 1])."""
    return np.floor((np.degrees(np.arcsin(np.clip(q, -1, 1))) - e0_deg) / step_deg).astype(np.int64)


def azimuth_bins_exact(x: np.ndarray, y: np.ndarray, step_deg: float, cols: int) -> np.ndarray:
    """The formula: azimuth column (int64) of direction (x, y), azimuth in [0, 360) degrees by adding 360
    to the negative ones (a tiny negative angle rounds up to 360: column 0 again)."""
    az = np.degrees(np.arctan2(y, x))
    az = np.where(az < 0.0, az + 360.0, az)
    j = np.floor(az / step_deg).astype(np.int64)
    j[j >= cols] = 0
    return j


def pseudo_angle(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``y / (|x| + |y|)`` where ``x >= 0``, ``2 - y / (|x| + |y|)`` elsewhere: in [-1, 3], increasing with
    the angle of (x, y) from -90 to 270 degrees. The origin gets 0, a bucket that holds a bin edge (the
    formula decides its bin)."""
    s = np.abs(x) + np.abs(y)
    t = np.divide(y, s, out=np.zeros_like(s), where=s > 0)  # subnormal directions too
    return np.where(x >= 0.0, t, 2.0 - t)


def _direction(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A direction (x, y) whose pseudo-angle is ``p`` (the inverse of :func:`pseudo_angle`)."""
    right = p <= 1.0
    t = np.where(right, p, 2.0 - p)
    x = 1.0 - np.abs(t)
    return np.where(right, x, -x), t


class _Table:
    """Bins of a coordinate u in [lo, hi] by bucket, where the bin is the same across the bucket, else
    ``unsure`` (a bin edge inside; also the first and last buckets, which catch u outside the range or not
    finite). One small integer table, so one lookup a point."""

    def __init__(self, lo: float, hi: float, buckets: int, exact) -> None:
        self.lo, self.scale, self.last = lo, buckets / (hi - lo), buckets - 1
        ends = lo + (hi - lo) * np.arange(buckets + 1) / buckets
        below, above = exact(ends[:-1] - PAD), exact(ends[1:] + PAD)
        # the smallest integer type that holds the bins and, below them, the mark (a bin equal to int64's
        # mark, a NaN's, only sends its points to the formula)
        dtype = next(t for t in (np.int16, np.int32, np.int64)
                     if t is np.int64 or np.iinfo(t).min < below.min() and below.max() <= np.iinfo(t).max)
        self.unsure = np.iinfo(dtype).min
        self.bins = np.where(below == above, below, self.unsure).astype(dtype)
        self.bins[[0, -1]] = self.unsure

    def __call__(self, u: np.ndarray, exact_at) -> np.ndarray:
        """Bins (int64) of ``u``; ``exact_at(rows)`` gives the formula's bins of the points ``rows``."""
        k = ((u - self.lo) * self.scale).astype(np.intp)  # not finite: any integer, clipped to a guard bucket
        np.clip(k, 0, self.last, out=k)
        looked_up = self.bins[k]
        rows = np.flatnonzero(looked_up == self.unsure)
        out = looked_up.astype(np.int64)
        if len(rows):
            out[rows] = exact_at(rows)
        return out


@lru_cache(maxsize=8)
def _tables(e0_deg: float, step_el_deg: float, step_az_deg: float, cols: int) -> tuple[_Table, _Table]:
    elevation = _Table(-1.0, 1.0, 2**16, lambda q: elevation_bins_exact(q, e0_deg, step_el_deg))
    azimuth = _Table(-1.0, 3.0, 2**17, lambda p: azimuth_bins_exact(*_direction(p), step_az_deg, cols))
    return elevation, azimuth


def angle_bins(x: np.ndarray, y: np.ndarray, z: np.ndarray, r: np.ndarray, e0_deg: float,
               step_el_deg: float, step_az_deg: float, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """(elevation bin, azimuth column), int64, of points given as coordinate rows x, y, z (metres, sensor
    frame) with their ranges ``r``: :func:`elevation_bins_exact` of ``z / max(r, 1e-9)`` and
    :func:`azimuth_bins_exact` of (x, y), bit for bit."""
    elevation, azimuth = _tables(float(e0_deg), float(step_el_deg), float(step_az_deg), int(cols))
    q = np.clip(z / np.maximum(r, 1e-9), -1, 1)
    i = elevation(q, lambda rows: elevation_bins_exact(q[rows], e0_deg, step_el_deg))
    j = azimuth(pseudo_angle(x, y), lambda rows: azimuth_bins_exact(x[rows], y[rows], step_az_deg, cols))
    return i, j
