"""RING (Lu et al.), as used by Han et al. 2024 for inter-robot place recognition on 2.5D submaps.

1. Bird's-eye image: the submap's heights above ground, clipped to ``height_clip_m`` and scaled to [0, 1]
   (unknown cells 0), inside the grid's inscribed disk.
2. Radon sinogram D(theta, d) over theta in [0, pi).
3. Translation invariance (eq. 1): S = |F_d(D)|, the magnitude of the 1D DFT along d. A translation t
   shifts row theta by t . (cos theta, sin theta), which only changes the phase.
4. Rotation (eq. 2): rotating the image by psi circularly shifts S along theta by psi (mod pi), so the
   circular cross-correlation along theta, C(alpha) = sum S_Q(theta) S_M(theta + alpha), peaks at the
   relative yaw modulo pi; its maximum (descriptors have unit norm) is the match score.
5. The pi ambiguity (|F| of a reversed row is the same) is resolved with the translation: the query
   image is rotated by yaw and by yaw + pi, each phase-correlated with the map image, and the higher
   peak gives (x, y, yaw).

Frames: grids are keyframe-centred (x forward, y left, metres). A match returns ``T_map_query``, the
pose of the query keyframe in the map keyframe's frame, in SE(2) (x, y in metres, yaw in radians).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dslam.grids.heightgrid import HeightGrid
from dslam.place.phase import (
    aligned,
    aligned_many,
    block_mean,
    correlate_spectra,
    flip_phase,
    padded_fft,
    rotate_image,
    transform_images,
    whiten,
)
from dslam.place.radon import sinogram


class RingParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    n_angles: int = Field(120, ge=8)
    height_clip_m: float = Field(6.0, gt=0)
    n_freq: int = Field(40, ge=2, description="low distance frequencies kept in the descriptor")
    coarse_translation: int = Field(2, ge=1, le=4, description="pose a query's matches on images this many "
                                    "times coarser (block means; images whose side it does not divide at "
                                    "full resolution), refine the plausible ones; 1: all at full resolution")
    coarse_slack: float = Field(0.1, ge=0, le=1, description="a coarse match is refined only if its images "
                                "aligned at the coarse pose correlate within this much of the threshold")
    coarse_gate_margin: float | None = Field(0.05, ge=-1, le=1, description="before that, its coarse images "
                                             "aligned at the coarse pose must correlate by that threshold "
                                             "plus this (coarse images correlate higher; None: no such test)")


@dataclass
class RingDescriptor:
    spectrum_fft: np.ndarray  # (n_angles // 2 + 1, n_freq) complex64: rFFT along theta of the unit-norm S
    image: np.ndarray  # (n, n) float32 bird's-eye image, for the translation step
    cell_m: float
    _image_fft: np.ndarray | None = field(default=None, repr=False)  # whitened spectrum, made on first use
    _coarse: dict = field(default_factory=dict, repr=False)  # factor -> (image, whitened spectrum)

    @property
    def image_fft(self) -> np.ndarray:
        """Zero-padded 2D real FFT of the image, whitened (:func:`whiten`): phase correlation against this
        descriptor reuses it."""
        if self._image_fft is None:
            self._image_fft = whiten(padded_fft(self.image))
        return self._image_fft

    def coarse(self, factor: int) -> tuple[np.ndarray, np.ndarray]:
        """The image coarsened ``factor`` times (:func:`block_mean`) and its whitened padded spectrum."""
        if factor not in self._coarse:
            img = block_mean(self.image, factor)
            self._coarse[factor] = (img, whiten(padded_fft(img)))
        return self._coarse[factor]


def bev_image(grid: HeightGrid, height_clip_m: float) -> np.ndarray:
    """Square bird's-eye image of a height grid: clipped heights in [0, 1], zero outside the disk."""
    h = np.nan_to_num(grid.heights, nan=0.0)
    ny, nx = h.shape
    n = min(nx, ny)
    h = h[(ny - n) // 2 : (ny - n) // 2 + n, (nx - n) // 2 : (nx - n) // 2 + n]
    img = np.clip(h / height_clip_m, 0.0, 1.0).astype(np.float32)
    c = np.arange(n) - n / 2 + 0.5
    X, Y = np.meshgrid(c, c)
    img[X**2 + Y**2 > (n / 2) ** 2] = 0.0
    return img


class Ring:
    """Describes height grids and matches RING descriptors (one query against many at once)."""

    name = "ring"

    def __init__(self, params: RingParams = RingParams()):
        self.p = params

    def describe(self, grid: HeightGrid) -> RingDescriptor:
        img = bev_image(grid, self.p.height_clip_m)
        # Frequency 0 is each projection's total mass, the same at every angle: no information.
        spec = np.abs(np.fft.rfft(sinogram(img, self.p.n_angles), axis=1))[:, 1 : self.p.n_freq + 1]
        spec -= spec.mean()  # zero mean and unit norm: the correlation is a normalised cross-correlation
        spec /= max(float(np.linalg.norm(spec)), 1e-12)
        return RingDescriptor(np.fft.rfft(spec, axis=0).astype(np.complex64), img, grid.cell_m)

    stack_axis = 1  # databases stack RING spectra as (theta-frequency, entry, distance-frequency)

    @staticmethod
    def stack_vector(desc: RingDescriptor) -> np.ndarray:
        return desc.spectrum_fft

    def correlate(self, query: RingDescriptor, stacked_fft: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scores (M,) and yaws mod pi (M,) of ``query`` against M stacked spectra (K/2+1, M, F).

        The correlation along theta is summed over distance frequencies before the inverse FFT (it is
        linear), and S is real, so half of its theta spectrum suffices: one batched matrix-vector product
        per theta frequency, then one inverse real FFT per entry.
        """
        if stacked_fft.shape[1] == 0:
            return np.zeros(0), np.zeros(0)
        g = (stacked_fft @ np.conj(query.spectrum_fft)[:, :, None])[..., 0].T  # (M, K/2+1)
        corr = np.fft.irfft(g, n=self.p.n_angles, axis=1)  # (M, K): C(alpha) for alpha = pi k / K
        k = corr.shape[1]
        best = corr.argmax(axis=1)
        rows = np.arange(len(corr))
        # sub-bin peak by a parabola through the neighbours
        c0, cm, cp = corr[rows, best], corr[rows, (best - 1) % k], corr[rows, (best + 1) % k]
        denom = cm - 2 * c0 + cp
        frac = np.where(np.abs(denom) > 1e-12, 0.5 * (cm - cp) / denom, 0.0)
        yaw = np.pi * (best + np.clip(frac, -0.5, 0.5)) / k
        return c0, yaw

    def relative_pose(self, query: RingDescriptor, target: RingDescriptor,
                      yaw_mod_pi: float) -> tuple[np.ndarray, float]:
        """Full (x, y, yaw) of the query in the target frame, resolving yaw vs yaw + pi by translation.

        Returns ``(xyyaw, peak)``, the peak being the normalised phase-correlation maximum.
        """
        return self.relative_poses(query, [target], [yaw_mod_pi])[0]

    def relative_poses(self, query: RingDescriptor, targets: list[RingDescriptor],
                       yaws_mod_pi) -> list[tuple[np.ndarray, float]]:
        """:meth:`relative_pose` of one query against many targets (each at its own yaw mod pi), with the
        FFTs of all of them in one batch (:func:`padded_fft`). The poses are those of one call a target,
        to the FFTs' rounding (about 1e-7 m)."""
        return _poses(query.image, [t.image_fft for t in targets], targets[0].cell_m if targets else 1.0,
                      yaws_mod_pi)

    def candidate_poses(self, query: RingDescriptor, targets: list[RingDescriptor], yaws_mod_pi,
                        min_aligned: float) -> list[np.ndarray | None]:
        """(x, y, yaw) of the query against each target, or None for a target it cannot match: the
        :meth:`relative_poses` of those whose images, aligned at a coarse pose, correlate within
        ``coarse_slack`` of ``min_aligned``. The coarse poses come from the translation step on images
        ``coarse_translation`` times coarser (4 times fewer FFT points at 2: the padded FFTs are most of
        a query's cost), which also chooses between yaw and yaw + pi; only the targets kept are refined
        at full resolution (:meth:`refine_pose`). Most matches of a query without a revisit fail by far
        and need no full-resolution FFT. ``coarse_translation: 1``: every target at full resolution."""
        f = self.p.coarse_translation
        if f == 1 or not targets or any(n % f for n in query.image.shape):  # blocks would shift the centre
            return [xyyaw for xyyaw, _ in self.relative_poses(query, targets, yaws_mod_pi)]
        coarse = np.array([xyyaw for xyyaw, _ in _poses(query.coarse(f)[0], [t.coarse(f)[1] for t in targets],
                                                        f * targets[0].cell_m, yaws_mod_pi)])
        return [self.refine_pose(query, t, xyyaw) if plausible else None
                for t, xyyaw, plausible in zip(targets, coarse, self._plausible(query, targets, coarse,
                                                                                 min_aligned))]

    def _plausible(self, query: RingDescriptor, targets: list[RingDescriptor], xyyaws: np.ndarray,
                   min_aligned: float) -> list[bool]:
        """Whether each match posed at its coarse pose (``xyyaws`` (m, 3)) is worth refining: its
        full-resolution images aligned there correlate by ``min_aligned - coarse_slack``; first, its coarse
        images (4 times fewer pixels to move, all matches' in one batch) by that plus
        ``coarse_gate_margin``. Smoothed images correlate higher: on the
        demo's 14,400 matches (r0's keyframes against r1's submaps and back, ``realism: kitti``,
        ``min_aligned`` 0.3, coarsening 2) the full-resolution score was about 0.71 times the coarse one
        less 0.08, no match the full-resolution test kept (0.2) scored below 0.31 coarse, and none that was
        then verified below 0.42; the coarse test at 0.25 (a margin below 0.31) drops 61 % of the matches
        and keeps every one the full-resolution test keeps (``experiments/coarse_gate.py``)."""
        threshold = min_aligned - self.p.coarse_slack
        gate = (np.ones(len(targets), bool) if self.p.coarse_gate_margin is None else
                self.coarse_aligned_scores(query, targets, xyyaws) >= threshold + self.p.coarse_gate_margin)
        kept = np.flatnonzero(gate)
        full = np.zeros(len(targets), bool)
        if len(kept):
            full[kept] = aligned_many(query.image, [targets[k].image for k in kept], xyyaws[kept],
                                      targets[0].cell_m) >= threshold
        return full.tolist()

    def coarse_aligned_score(self, query: RingDescriptor, target: RingDescriptor, xyyaw: np.ndarray) -> float:
        """:meth:`aligned_score` on the images ``coarse_translation`` times coarser (pixels of that many
        cells)."""
        return float(self.coarse_aligned_scores(query, [target], np.asarray(xyyaw)[None])[0])

    def coarse_aligned_scores(self, query: RingDescriptor, targets: list[RingDescriptor],
                              xyyaws: np.ndarray) -> np.ndarray:
        """:meth:`coarse_aligned_score` against each target at its own pose (``xyyaws`` (m, 3)), at once."""
        f = self.p.coarse_translation
        return aligned_many(query.coarse(f)[0], [t.coarse(f)[0] for t in targets], xyyaws,
                            f * targets[0].cell_m)

    def refine_pose(self, query: RingDescriptor, target: RingDescriptor, xyyaw: np.ndarray) -> np.ndarray:
        """The full-resolution translation of the query at the yaw of ``xyyaw``: what
        :meth:`relative_pose` finds when it chooses the same one of yaw and yaw + pi."""
        rotated = rotate_image(query.image, float(xyyaw[2]))
        shifts, _ = correlate_spectra(target.image_fft[None], whiten(padded_fft(rotated))[None],
                                      target.image.shape)
        return np.array([shifts[0, 0] * target.cell_m, shifts[0, 1] * target.cell_m, float(xyyaw[2])])

    def verify(self, query: RingDescriptor, target: RingDescriptor,
               yaw_mod_pi: float) -> tuple[np.ndarray, float]:
        """Relative pose and :meth:`aligned_score` at it."""
        xyyaw, _ = self.relative_pose(query, target, yaw_mod_pi)
        return xyyaw, self.aligned_score(query, target, xyyaw)

    def aligned_score(self, query: RingDescriptor, target: RingDescriptor, xyyaw: np.ndarray) -> float:
        """Normalised cross-correlation of the two images once the query is moved by ``xyyaw``.

        The spectral score is blind to translation, so keyframes along one street score alike; after
        alignment their overlap, and this score, falls with the distance between them.
        """
        return aligned(query.image, target.image, xyyaw, target.cell_m)


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def _poses(query_image: np.ndarray, target_ffts: list[np.ndarray], cell_m: float,
           yaws_mod_pi) -> list[tuple[np.ndarray, float]]:
    """(x, y, yaw) of a query image against targets given by their whitened spectra (cells of ``cell_m``),
    each at its yaw mod pi, with yaw or yaw + pi chosen by the higher phase-correlation peak."""
    if not target_ffts:
        return []
    yaws = np.asarray(yaws_mod_pi, float)
    rotated = transform_images(query_image, np.c_[yaws, np.zeros((len(yaws), 2))])  # (M, n, n)
    at_yaw = whiten(padded_fft(rotated))
    # rotating by a further pi about the image centre flips both axes, exactly, and the spectrum of a
    # flipped real image is the conjugate one times a phase ramp: no second FFT
    spectra = np.stack([at_yaw, flip_phase(rotated.shape[-2:]) * np.conj(at_yaw)])  # (2, M, ...)
    m = len(target_ffts)
    shifts, peaks = correlate_spectra(np.stack(target_ffts)[None], spectra, query_image.shape)
    shifts, peaks = shifts.reshape(2 * m, 2), peaks.reshape(2 * m)
    out = []
    for k, yaw in enumerate(yaws_mod_pi):
        j = k if peaks[k] >= peaks[m + k] else m + k  # the higher peak; yaw on a tie
        tx, ty = shifts[j]
        yaw = _wrap(yaw + (np.pi if j >= m else 0.0))
        out.append((np.array([tx * cell_m, ty * cell_m, yaw]), float(peaks[j])))
    return out
