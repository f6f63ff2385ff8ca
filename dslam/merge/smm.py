"""Spectra-based map merging (SMM; Carpin 2008, as Lee uses it in ``000``).

1. Rotation: the Hough spectrum HS(theta) = sum_rho H(rho, theta)^2 of each map's occupied cells; rotating
   a map circularly shifts its spectrum (period pi), so the peaks of the circular cross-correlation of the
   two spectra are rotation hypotheses, each with its twin theta + pi.
2. Translation: for each rotation, B's occupied cells are rotated into A's orientation; the peaks of the
   cross-correlation of the two maps' x spectra (occupied cells per column) and y spectra (per row) give
   dx and dy hypotheses (``translation: spectra``, the papers' method). With partial overlap the 1D
   spectra mix the overlapping part with the rest, so the default (``correlation``) takes the peaks of
   the 2D cross-correlation of the occupied cells instead (one FFT per rotation), measured side by side
   in ``experiments/bench_merge.py``.
3. Every (theta, dx, dy) combination is ranked by how many of B's occupied cells land within one cell of
   A's occupied cells (Lee's overlap with a one-cell tolerance, which forgives the aliasing of rotated
   walls). The acceptance index alone ranks badly: a placement where B overlaps A only in free space
   agrees perfectly.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dslam.merge.grid import Cell, MapTransform, OccupancyGrid, check_pair, wrap
from dslam.merge.raster import dilate3


class Translation(str, Enum):
    SPECTRA = "spectra"  # the papers' x and y spectra
    CORRELATION = "correlation"  # 2D cross-correlation of the occupied cells (FFT)


class SmmParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    translation: Translation = Translation.CORRELATION
    n_theta: int = Field(360, ge=36, description="Hough angles over [0, pi)")
    rotations: int = Field(8, ge=1, description="rotation peaks kept (each with its twin + pi)")
    translations: int = Field(3, ge=1, description="peaks kept per axis")
    hypotheses: int = Field(5, ge=1)


@dataclass
class Hypothesis:
    T: MapTransform
    score: float  # higher is better (acceptance index for SMM; minus the cost for searches)


def hough_spectrum(points: np.ndarray, centre: np.ndarray, n_theta: int) -> np.ndarray:
    """HS(theta) for theta = k pi / n_theta, of points (K, 2) about ``centre``."""
    th = np.arange(n_theta) * np.pi / n_theta
    p = (points - centre).astype(np.float32)  # cells: single precision rounds them exactly
    c, s = np.cos(th).astype(np.float32), np.sin(th).astype(np.float32)
    rho = np.rint(p[:, :1] * c + p[:, 1:] * s).astype(np.int32)  # (K, n_theta)
    off = rho.min()
    n_rho = int(rho.max() - off) + 1
    flat = (np.arange(n_theta, dtype=np.int32) * n_rho + (rho - off)).ravel()  # (theta, rho) bins
    H = np.bincount(flat, minlength=n_theta * n_rho).reshape(n_theta, n_rho).astype(float)
    return (H**2).sum(axis=1)


def _circular_xcorr(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """c[k] = sum_i a[i + k] b[i] (circular): large where a is b shifted by k."""
    return np.real(np.fft.ifft(np.fft.fft(a) * np.conj(np.fft.fft(b))))


def _peaks(signal: np.ndarray, n: int, circular: bool = False) -> list[float]:
    """Indices of the n highest local maxima, refined to sub-sample by a parabola."""
    s = np.r_[signal[-1], signal, signal[0]] if circular else np.r_[-np.inf, signal, -np.inf]
    idx = np.flatnonzero((s[1:-1] > s[:-2]) & (s[1:-1] >= s[2:]))  # local maxima (a plateau's first)
    idx = idx[np.argsort(signal[idx])[::-1][:n]] if len(idx) else np.array([int(np.argmax(signal))])
    out = []
    for i in idx:
        cm, c0, cp = signal[(i - 1) % len(signal)], signal[i], signal[(i + 1) % len(signal)]
        d = cm - 2 * c0 + cp
        out.append(i + (0.5 * (cm - cp) / d if abs(d) > 1e-12 else 0.0))
    return out


def _spectrum(values: np.ndarray, lo: int, n: int) -> np.ndarray:
    k = np.rint(values).astype(np.int64) - lo
    return np.bincount(k[(k >= 0) & (k < n)], minlength=n).astype(float)


def smm(a: OccupancyGrid, b: OccupancyGrid, p: SmmParams = SmmParams()) -> list[Hypothesis]:
    """Ranked (theta, dx, dy) hypotheses placing B in A (best first)."""
    check_pair(a, b)
    occ_a, occ_b = a.points(Cell.OCCUPIED), b.points(Cell.OCCUPIED)
    near_a = dilate3(a.occupied)
    hs_a, hs_b = hough_spectrum(occ_a, a.centre, p.n_theta), hough_spectrum(occ_b, b.centre, p.n_theta)
    # a(theta) = b(theta - rot): the shift of a against b is the rotation of B into A
    rots = [k * np.pi / p.n_theta for k in _peaks(_circular_xcorr(hs_a, hs_b), p.rotations, circular=True)]
    span = int(max(a.shape + b.shape)) * 2
    lo = -span // 2
    xa, ya = _spectrum(occ_a[:, 0], lo, span), _spectrum(occ_a[:, 1], lo, span)
    correlate = _Correlator(near_a, occ_b) if p.translation is Translation.CORRELATION else None
    out = []
    for rot in rots:
        for theta in (rot, rot + np.pi):
            moved = MapTransform(0.0, 0.0, wrap(theta)).apply(occ_b, a.centre, b.centre)
            if p.translation is Translation.SPECTRA:
                xb, yb = _spectrum(moved[:, 0], lo, span), _spectrum(moved[:, 1], lo, span)
                dxs = [_shift(k, span)
                       for k in _peaks(_circular_xcorr(xa, xb), p.translations, circular=True)]
                dys = [_shift(k, span)
                       for k in _peaks(_circular_xcorr(ya, yb), p.translations, circular=True)]
                shifts = [(dx, dy) for dx in dxs for dy in dys]
            else:
                shifts = correlate.shifts(moved, p.translations ** 2)
            for dx, dy in shifts:
                T = MapTransform(dx, dy, wrap(theta))
                out.append(Hypothesis(T, tolerant_overlap(near_a, occ_b, T, a, b)))
    out.sort(key=lambda h: -h.score)
    return out[: p.hypotheses]


def tolerant_overlap(near_a: np.ndarray, occ_b: np.ndarray, T: MapTransform, a: OccupancyGrid,
                     b: OccupancyGrid) -> float:
    """Share of B's occupied cells landing on ``near_a`` (A's occupied cells, dilated) under T."""
    p = np.rint(T.apply(occ_b, a.centre, b.centre)).astype(np.int64)
    h, w = near_a.shape
    inside = (p[:, 1] >= 0) & (p[:, 1] < h) & (p[:, 0] >= 0) & (p[:, 0] < w)
    hit = np.zeros(len(p), bool)
    hit[inside] = near_a[p[inside, 1], p[inside, 0]]
    return float(hit.mean())


def fast_fft_length(n: int) -> int:
    """The smallest 2^i 3^j 5^k at least ``n``: lengths the FFT handles fastest."""
    best = 1 << max(int(n - 1).bit_length(), 0)
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            m = p35 << max(int(-(-n // p35) - 1).bit_length(), 0)  # p35 * 2^i >= n, smallest
            best = min(best, m)
            p35 *= 3
        p5 *= 5
    return best


class _Correlator:
    """2D cross-correlation of B's moved occupied cells against ``near_a`` by FFT (numpy's, in single
    precision, rounded to whole counts of cells; equal counts are ordered by their lag, so the noise of
    one FFT library against another never picks among them). A's spectrum is taken once, at a size that holds
    B turned by any angle without wrap-around: the diameter of B's occupied cells beside A."""

    def __init__(self, near_a: np.ndarray, occ_b: np.ndarray):
        diameter = int(np.ceil(np.hypot(*np.ptp(occ_b, axis=0)))) + 2 if len(occ_b) else 2
        h, w = near_a.shape
        self.shape = (fast_fft_length(h + diameter), fast_fft_length(w + diameter))
        self.spectrum_a = np.fft.rfft2(near_a.astype(np.float32), self.shape)

    def shifts(self, moved_b: np.ndarray, n: int) -> list[tuple[float, float]]:
        """The n best (dx, dy) that move points ``moved_b`` (A's frame) onto A's image, 3 cells apart."""
        shape = self.shape
        lo = np.floor(moved_b.min(axis=0)).astype(int)
        q = np.rint(moved_b - lo).astype(np.int64)
        hb, wb = int(q[:, 1].max()) + 1, int(q[:, 0].max()) + 1
        img_b = np.zeros((hb, wb), np.float32)
        img_b[q[:, 1], q[:, 0]] = 1.0
        corr = np.fft.irfft2(self.spectrum_a * np.conj(np.fft.rfft2(img_b, shape)), shape)
        counts = np.rint(corr).astype(np.int64).ravel()  # cells of B on A: whole numbers, FFT noise off
        m = min(20 * n, counts.size)
        kth = np.partition(counts, counts.size - m)[counts.size - m]  # the m-th largest count
        # ties at it all kept, ordered below (no FFT noise decides); lags with no cell of B on A left out
        top = np.flatnonzero(counts >= max(kth, 1))
        r, c = np.unravel_index(top, shape)
        r = np.where(r > shape[0] - hb, r - shape[0], r)
        c = np.where(c > shape[1] - wb, c - shape[1], c)
        out = []
        for k in np.lexsort((c, r, -counts[top]))[:m]:  # most cells first, then the lowest row, column lag
            shift = (float(c[k] - lo[0]), float(r[k] - lo[1]))  # image b's origin lands at (c, r) of A
            if all(abs(shift[0] - s[0]) > 3 or abs(shift[1] - s[1]) > 3 for s in out):
                out.append(shift)
            if len(out) == n:
                break
        return out


def _shift(k: float, n: int) -> float:
    return k - n if k > n / 2 else k
