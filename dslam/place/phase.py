"""Bird's-eye images moved and phase-correlated: the image side of RING's translation step
(:mod:`dslam.place.ring`).

Images are square float32 arrays with x along columns and y along rows, turned about their centre;
shifts are in pixels. Spectra are padded to twice the image side (no wrap-around in correlation) and
whitened to unit magnitude, so that their product is the normalised cross-power spectrum.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.fft


def block_mean(img: np.ndarray, factor: int) -> np.ndarray:
    """Means of ``factor`` x ``factor`` blocks (an image whose side is not a multiple loses its last
    rows and columns, and then its centre moves). Where ``factor`` divides both sides the coarse image
    keeps the centre, about which images are turned: a coarse pixel spans ``factor`` fine ones."""
    n0, n1 = (img.shape[0] // factor) * factor, (img.shape[1] // factor) * factor
    return img[:n0, :n1].reshape(n0 // factor, factor, n1 // factor, factor).mean(axis=(1, 3))


def rotate_image(img: np.ndarray, yaw: float) -> np.ndarray:
    """Content at p (x along columns, y along rows, about the centre) moves to R(yaw) p."""
    return transform_image(img, yaw, 0.0, 0.0)


def transform_image(img: np.ndarray, yaw: float, tx: float, ty: float) -> np.ndarray:
    """Content at p moves to R(yaw) p + (tx, ty) (pixels; x along columns, y along rows, about the centre)."""
    return transform_images(img, np.array([[yaw, tx, ty]]))[0]


def transform_images(img: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """A square image moved by each of ``poses`` ((m, 3): yaw in radians, tx and ty in pixels; content at p
    moves to R(yaw) p + (tx, ty)): (m, n, n) float32, bilinear, 0 where the source point lies outside the
    image (beyond its outer pixel centres). Computed as ``scipy.ndimage.affine_transform(order=1,
    mode="constant")`` computes it (the same sums in the same order, so the same bits: tried on some 45
    million pixels of random images and poses, right angles included; ``tests/test_place_phase.py``),
    for a stack of poses at once: scipy's general spline path, one call an image, was most of RING's
    verification."""
    if img.ndim != 2 or img.shape[0] != img.shape[1]:
        raise ValueError(f"transform_images: a square image is needed, not one of shape {img.shape}")
    n = img.shape[0]
    c = np.array([n / 2 - 0.5, n / 2 - 0.5])
    poses = np.asarray(poses, np.float64)
    if poses.ndim != 2 or poses.shape[1] != 3:
        raise ValueError(f"transform_images: poses of shape (m, 3) are needed, not {poses.shape}")
    cs, sn = np.cos(poses[:, 0]), np.sin(poses[:, 0])
    # input (row, col) = M @ output (row, col) + offset: input_xy = R(-yaw) (output_xy - t)
    M = np.stack([np.stack([cs, -sn], 1), np.stack([sn, cs], 1)], 1)  # (m, 2, 2)
    moved_centre = c + poses[:, [2, 1]]  # c + (ty, tx)
    offset = _offsets(c, M, moved_centre)
    g = np.arange(n, dtype=np.float64)
    # as scipy's C loop sums them: (offset + row M[0, 0]) + col M[0, 1], likewise for the column
    rows = (offset[:, 0, None, None] + M[:, 0, 0, None, None] * g[:, None]) + M[:, 0, 1, None, None] * g
    cols = (offset[:, 1, None, None] + M[:, 1, 0, None, None] * g[:, None]) + M[:, 1, 1, None, None] * g
    rows, cols = rows.reshape(-1), cols.reshape(-1)
    # a pixel takes a value only if its source point lies inside the image and one of the four source
    # pixels it reads is not 0 (a bird's-eye image is mostly unknown, 0, and zero outside its disk: a third
    # less work for a batch); both tests on every pixel, then one selection
    taken = (rows >= 0) & (rows <= n - 1)
    taken &= (cols >= 0) & (cols <= n - 1)
    r0, c0 = np.floor(rows), np.floor(cols)
    # a source pixel for every pixel, 0 for those outside (or not finite), so the lookup stays in the image
    i = np.where(taken, r0, 0).astype(np.intp) * n + np.where(taken, c0, 0).astype(np.intp)
    taken &= _live(img)[i]
    sel = np.flatnonzero(taken)  # only these pixels take a value; the others stay 0
    rows, cols, r0, c0, i = rows[sel], cols[sel], r0[sel], c0[sel], i[sel]
    wr0, wc0 = 1.0 - (rows - r0), 1.0 - (cols - c0)  # scipy's order-1 weights: the second is 1 - the first
    wr1, wc1 = 1.0 - wr0, 1.0 - wc0
    # on the last row or column the second neighbour has weight 0: any pixel of the image will do
    down, right = np.where(r0 < n - 1, n, 0), (c0 < n - 1).astype(np.intp)
    v = np.asarray(img, np.float64).reshape(-1)
    value = v[i] * wr0 * wc0
    value += v[i + right] * wr0 * wc1
    i += down
    value += v[i] * wr1 * wc0
    value += v[i + right] * wr1 * wc1
    out = np.zeros(len(poses) * n * n, np.float32)
    out[sel] = value
    return out.reshape(len(poses), n, n)


def _offsets(c: np.ndarray, M: np.ndarray, moved_centre: np.ndarray) -> np.ndarray:
    """c - M[k] @ moved_centre[k] for each pose k ((m, 2)), rounded as one pose's matrix product rounds it
    (the batched product does; einsum, or the sums written out, round a quarter of the offsets differently
    in the last bit, which moves a source point on a pixel's edge to the other side)."""
    return c - (M @ moved_centre[:, :, None])[:, :, 0]


def _live(img: np.ndarray) -> np.ndarray:
    """(n * n,) bool: pixel (r, c) or one of its neighbours (r, c + 1), (r + 1, c), (r + 1, c + 1), the
    four an order-1 sample at (r + a, c + b) reads, is not 0."""
    live = img != 0
    live[:-1] |= live[1:]  # (r, c) or (r + 1, c)
    live[:, :-1] |= live[:, 1:]  # ... or the same one column on
    return live.reshape(-1)


def padded_fft(img: np.ndarray) -> np.ndarray:
    """2D real FFT over the last two axes, zero-padded to twice the size (no wrap-around in correlation).
    Threads: the caller's ``scipy.fft.set_workers`` (one by default; the in-process team uses every core,
    a networked robot's back half one, beside its odometry)."""
    n0, n1 = img.shape[-2:]
    return scipy.fft.rfft2(img, (2 * n0, 2 * n1), axes=(-2, -1))


@lru_cache(maxsize=8)
def flip_phase(shape: tuple[int, int]) -> np.ndarray:
    """The phase ramp P with padded_fft(x[::-1, ::-1]) = P conj(padded_fft(x)) for a real image x of
    ``shape`` (both axes flipped within the image, then zero-padded):
    exp(-2 pi i sum_a k_a (n_a - 1) / N_a)."""
    (n0, n1), (N0, N1) = shape, (2 * shape[0], 2 * shape[1])
    k0, k1 = np.arange(N0)[:, None], np.arange(N1 // 2 + 1)[None, :]
    return np.exp(-2j * np.pi * (k0 * (n0 - 1) / N0 + k1 * (n1 - 1) / N1)).astype(np.complex64)


def whiten(F: np.ndarray) -> np.ndarray:
    """A spectrum at unit magnitude (phase only), so that the product of two is their normalised
    cross-power spectrum: F_a conj(F_b) / |F_a conj(F_b)| = W_a conj(W_b)."""
    return F / np.maximum(np.abs(F), 1e-9)


def phase_correlate(a: np.ndarray, b: np.ndarray) -> tuple[tuple[float, float], float]:
    """Shift (x, y) in pixels that moves image ``b`` onto ``a`` (a(p) ~ b(p - s)), and the peak value."""
    shifts, peaks = correlate_spectra(whiten(padded_fft(a))[None], whiten(padded_fft(b))[None], a.shape)
    return (float(shifts[0, 0]), float(shifts[0, 1])), float(peaks[0])


def correlate_spectra(Wa: np.ndarray, Wb: np.ndarray,
                      shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Phase correlation of whitened padded spectra (:func:`whiten`; stacks that broadcast to (..., M,
    rows, cols)) of images of ``shape``: shifts (..., M, 2) (x, y) in pixels, refined to sub-pixel by a
    parabola along each axis, and peaks (..., M)."""
    pad = (2 * shape[0], 2 * shape[1])
    lead = np.broadcast_shapes(Wa.shape, Wb.shape)[:-2]
    r = scipy.fft.irfft2(Wa * np.conj(Wb), pad, axes=(-2, -1)).reshape(-1, *pad)  # (M, 2 n0, 2 n1)
    m = len(r)
    flat = r.reshape(m, -1).argmax(axis=1)
    iy, ix = np.unravel_index(flat, pad)
    rows = np.arange(m)
    peaks = r[rows, iy, ix]

    def sub(cm, c0, cp, i):  # parabolic sub-pixel refinement along one axis
        d = cm - 2 * c0 + cp
        safe = np.where(np.abs(d) > 1e-12, d, 1.0)
        return i + np.where(np.abs(d) > 1e-12, 0.5 * (cm - cp) / safe, 0.0)

    fy = sub(r[rows, (iy - 1) % pad[0], ix], peaks, r[rows, (iy + 1) % pad[0], ix], iy)
    fx = sub(r[rows, iy, (ix - 1) % pad[1]], peaks, r[rows, iy, (ix + 1) % pad[1]], ix)
    fy = np.where(fy > pad[0] / 2, fy - pad[0], fy)
    fx = np.where(fx > pad[1] / 2, fx - pad[1], fx)
    return np.stack([fx, fy], axis=1).astype(float).reshape(*lead, 2), peaks.astype(float).reshape(lead)


def aligned(query_image: np.ndarray, target_image: np.ndarray, xyyaw: np.ndarray, cell_m: float) -> float:
    """Normalised cross-correlation, over the pixels where either holds something, of the target image and
    the query image moved by ``xyyaw`` (metres, radians; pixels of ``cell_m``)."""
    return float(aligned_many(query_image, [target_image], np.asarray(xyyaw)[None], cell_m)[0])


def aligned_many(query_image: np.ndarray, target_images, xyyaws: np.ndarray, cell_m: float) -> np.ndarray:
    """:func:`aligned` of one query image against each target image at its own pose (``xyyaws`` (m, 3)),
    the moves in one batch (:func:`transform_images`) and the correlations too (:func:`masked_ncc`)."""
    xyyaws = np.asarray(xyyaws, float).reshape(-1, 3)
    if not len(xyyaws):
        return np.zeros(0)
    moved = transform_images(query_image, np.c_[xyyaws[:, 2], xyyaws[:, 0] / cell_m, xyyaws[:, 1] / cell_m])
    return masked_ncc(moved, np.stack([np.asarray(t, np.float32) for t in target_images]))


FLAT = 1e-10  # an image whose variance over the pixels is below this share of its sum of squares is flat


def masked_ncc(a: np.ndarray, b: np.ndarray, min_pixels: int = 10) -> np.ndarray:
    """Normalised cross-correlation of each pair of images ``a[k]``, ``b[k]`` (two (m, ...) stacks) over
    the pixels where either is above 0, in [-1, 1]; 0 for a pair with fewer than ``min_pixels`` such pixels
    or with an image flat over them (no structure to align).

    From the pairs' sums over those pixels, in float64 and all pairs at once: cov / sqrt(var_a var_b) with
    cov = sum(ab) - sum(a) sum(b) / n and var = sum(a^2) - sum(a)^2 / n. One pair at a time, centring the
    selected pixels in float32, was a sixth of a place query's verification; the two agree within 1e-6 on
    images with structure (3.3e-7 on 708 pairs of the demo's). The one-pass variance of a flat image is
    rounding alone, up to about 1e-13 of sum(a^2): below ``FLAT`` of it an image counts as flat."""
    m = len(a)
    if m == 0:
        return np.zeros(0)
    a, b = a.reshape(m, -1), b.reshape(m, -1)
    valid = (a > 0) | (b > 0)
    n = np.count_nonzero(valid, axis=1)
    a = np.where(valid, a.astype(np.float64), 0.0)
    b = np.where(valid, b.astype(np.float64), 0.0)
    sa, sb = a.sum(axis=1), b.sum(axis=1)
    saa, sbb = np.einsum("ij,ij->i", a, a), np.einsum("ij,ij->i", b, b)
    per = np.maximum(n, 1)
    cov = np.einsum("ij,ij->i", a, b) - sa * sb / per
    var_a, var_b = saa - sa * sa / per, sbb - sb * sb / per
    ok = (n >= min_pixels) & (var_a > FLAT * saa) & (var_b > FLAT * sbb)
    score = cov / np.sqrt(np.where(ok, var_a * var_b, 1.0))
    return np.where(ok, np.clip(score, -1.0, 1.0), 0.0)

