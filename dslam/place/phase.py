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
    M, offset = np.empty((len(poses), 2, 2)), np.empty((len(poses), 2))
    for k, (yaw, tx, ty) in enumerate(poses):
        cs, sn = np.cos(yaw), np.sin(yaw)
        # input (row, col) = M @ output (row, col) + offset: input_xy = R(-yaw) (output_xy - t)
        M[k] = [[cs, -sn], [sn, cs]]
        offset[k] = c - M[k] @ (c + np.array([ty, tx]))
    g = np.arange(n, dtype=np.float64)
    # as scipy's C loop sums them: (offset + row M[0, 0]) + col M[0, 1], likewise for the column
    rows = (offset[:, 0, None, None] + M[:, 0, 0, None, None] * g[:, None]) + M[:, 0, 1, None, None] * g
    cols = (offset[:, 1, None, None] + M[:, 1, 0, None, None] * g[:, None]) + M[:, 1, 1, None, None] * g
    inside = (rows >= 0) & (rows <= n - 1)
    inside &= (cols >= 0) & (cols <= n - 1)
    sel = np.flatnonzero(inside)  # only these pixels take a value; the others stay 0
    rows, cols = rows.reshape(-1)[sel], cols.reshape(-1)[sel]
    r0, c0 = np.floor(rows), np.floor(cols)
    i = r0.astype(np.intp) * n + c0.astype(np.intp)
    # a pixel whose four source pixels are all 0 stays 0 (a bird's-eye image is mostly unknown, 0, and
    # zero outside its disk: a third less work for a batch)
    live = _live(img)[i]
    sel, rows, cols, r0, c0, i = sel[live], rows[live], cols[live], r0[live], c0[live], i[live]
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
    the moves in one batch (:func:`transform_images`)."""
    xyyaws = np.asarray(xyyaws, float).reshape(-1, 3)
    moved = transform_images(query_image, np.c_[xyyaws[:, 2], xyyaws[:, 0] / cell_m, xyyaws[:, 1] / cell_m])
    return np.array([_ncc(a, b) for a, b in zip(moved, target_images)])


def _ncc(moved: np.ndarray, target_image: np.ndarray) -> float:
    valid = (moved > 0) | (target_image > 0)
    a, b = moved[valid], target_image[valid]
    if a.size < 10:
        return 0.0
    a, b = a - a.mean(), b - b.mean()
    return float(a @ b / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-12))
