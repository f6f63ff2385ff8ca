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
from scipy.ndimage import affine_transform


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
    n = img.shape[0]
    c = np.array([n / 2 - 0.5, n / 2 - 0.5])
    cs, sn = np.cos(yaw), np.sin(yaw)
    # affine_transform maps output (row, col) to input (row, col): input = M @ output + offset, with
    # input_xy = R(-yaw) (output_xy - t); written in (row, col) order:
    M = np.array([[cs, -sn], [sn, cs]])
    t_rc = np.array([ty, tx])
    offset = c - M @ (c + t_rc)
    return affine_transform(img, M, offset=offset, order=1, mode="constant", cval=0.0)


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
    moved = transform_image(query_image, xyyaw[2], xyyaw[0] / cell_m, xyyaw[1] / cell_m)
    valid = (moved > 0) | (target_image > 0)
    a, b = moved[valid], target_image[valid]
    if a.size < 10:
        return 0.0
    a, b = a - a.mean(), b - b.mean()
    return float(a @ b / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-12))
