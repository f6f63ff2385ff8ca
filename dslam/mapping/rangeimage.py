"""Spherical range image of one scan, and the see-through test that finds points in space a scan saw free.

A point p (sensor frame of the scan) falls in pixel (elevation, azimuth) of the image; the scan *saw
through* p when the returns around that pixel all lie farther than p by a margin: the beams passed p's
place without hitting anything there. Pixels without a return are unknown (no evidence either way), so
a surface outside the scan's view, or hidden behind something nearer, is never called seen-through.

A block of pixels with no return at all is unknown too, by default: on a real sensor a beam that does
not return has as often met a surface it cannot see (dark paint, glass, asphalt at grazing incidence or
beyond the detection level) as free space. Taking such blocks as free (``no_return_m``, the rule of the
ideal simulated sensor, whose beams always return from what they hit) removed 14 % of the static points
of simulated KITTI-08's first 80 frames under ``realism: kitti`` against 2.2 % without it (ground-truth
poses, no ground guard).
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dslam.mapping.angle_bins import angle_bins


class RangeImageParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    elevation_deg: tuple[float, float] = (-26.0, 4.0)
    elevation_step_deg: float = Field(0.45, gt=0)
    azimuth_step_deg: float = Field(0.4, gt=0)
    neighbourhood: int = Field(1, ge=0, description="pixels each side, rows and columns, that must agree")
    margin_m: float = Field(0.5, ge=0, description="a return must lie this much farther than the point ...")
    margin_per_m: float = Field(0.03, ge=0, description="... plus this much per metre of range")
    max_range_m: float = Field(100.0, gt=0, description="farther points are not tested")
    no_return_m: float | None = Field(None, gt=0, description="beams of a pixel block with no return "
                                      "reached this far (None: such a block is no evidence)")
    dropouts: int = Field(1, ge=0, description="missing returns tolerated in a pixel block (sensor dropouts)")


def _pixels(points: np.ndarray, p: RangeImageParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
    """(row, column, range m, rows, columns) of points (N, 3, sensor frame). Computed on the coordinates
    as three contiguous rows (2.3 times faster than on the (N, 3) columns, with the same bits); the
    elevation and azimuth bins by lookup tables (:mod:`dslam.mapping.angle_bins`: the arcsin / arctan2
    formula's bins, bit for bit, 2.2 times faster)."""
    x, y, z = np.ascontiguousarray(points.T)
    r = np.sqrt(x * x + y * y + z * z)
    rows = int(np.ceil((p.elevation_deg[1] - p.elevation_deg[0]) / p.elevation_step_deg))
    cols = int(np.ceil(360.0 / p.azimuth_step_deg))
    i, j = angle_bins(x, y, z, r, p.elevation_deg[0], p.elevation_step_deg, p.azimuth_step_deg, cols)
    return i, j, r, rows, cols


def _block(img: np.ndarray, k: int, op: np.ufunc, dtype) -> np.ndarray:
    """``op`` (minimum, add) over the (2k + 1) x (2k + 1) block around each pixel, rows held at the edge
    and columns wrapping (azimuth): what scipy's ``minimum_filter`` (``uniform_filter`` times the block,
    rounded, for counts) gives with ``mode=("nearest", "wrap")``, exact, a tenth of its cost on a scan."""
    a = np.asarray(img, dtype)
    rows = np.pad(a, ((k, k), (0, 0)), mode="edge")
    out = rows[: len(a)].copy()
    for s in range(1, 2 * k + 1):
        op(out, rows[s : s + len(a)], out=out)
    cols = out[:, np.arange(-k, a.shape[1] + k) % a.shape[1]]
    out = cols[:, : a.shape[1]].copy()
    for s in range(1, 2 * k + 1):
        op(out, cols[:, s : s + a.shape[1]], out=out)
    return out


class RangeImage:
    """Nearest return per pixel of a scan (sensor frame). Rows are the elevation bins where the scan has
    returns (its beams), so the image suits any beam count; a point between beams uses the nearest beam
    row, a point above or below every beam gets no evidence."""

    def __init__(self, points: np.ndarray, params: RangeImageParams = RangeImageParams()):
        self.p = params
        i, j, r, rows, self.cols = _pixels(points, params)
        ok = (i >= 0) & (i < rows) & (r > 0.5)
        img = np.full(rows * self.cols, np.inf, np.float32)
        np.minimum.at(img, i[ok] * self.cols + j[ok], r[ok].astype(np.float32))
        img = img.reshape(rows, self.cols)
        beams = np.flatnonzero(np.isfinite(img).any(axis=1))  # elevation bins that hold a beam
        self.row_of = np.full(rows, -1)  # elevation bin -> beam row, -1 outside the beams
        if len(beams):
            bins = np.arange(rows)
            nearest = np.abs(bins[:, None] - beams[None, :]).argmin(axis=1)
            gap = np.diff(beams).max(initial=1)
            self.row_of = np.where((bins >= beams[0] - gap) & (bins <= beams[-1] + gap), nearest, -1)
        img = img[beams]
        # Around each pixel (a block of neighbourhood pixels each side, wrapping in azimuth): with at most
        # `dropouts` pixels missing, the nearest return; in a block with no return at all, no evidence
        # unless no_return_m says how far such beams went; in a block of mixed known and unknown pixels,
        # no evidence (0, nearer than anything).
        k = params.neighbourhood
        if img.size == 0:
            self.near = np.zeros((0, self.cols), np.float32)
            return
        missing = _block(~np.isfinite(img), k, np.add, np.int32)
        near = np.where(missing <= params.dropouts, _block(img, k, np.minimum, np.float32), 0.0)
        far = missing >= (2 * k + 1) ** 2
        self.near = np.where(far, params.no_return_m or 0.0, near).astype(np.float32)

    def seen_through(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: points (N, 3, this scan's sensor frame) whose place the scan saw free."""
        return self.evidence(points)[0]

    def evidence(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(free, occupied), (N,) bool each, for points (N, 3, this scan's sensor frame): the scan saw the
        point's place free (every return around it farther by the margin), or occupied (the nearest return
        around it within the margin of it). Neither: no evidence (hidden by something nearer, unknown)."""
        return evidence_many([self], [points])[0]


def evidence_many(images: list[RangeImage], points: list[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
    """:meth:`RangeImage.evidence` of each ``points[k]`` (N_k, 3, in scan k's sensor frame) in
    ``images[k]`` (all with the same parameters): the pixels of all points in one pass, then each
    image's lookups. The same results as one call an image: a keyframe's points tested against some 30
    scans were small arrays, each call mostly numpy's overhead per operation."""
    if len(images) != len(points):
        raise ValueError(f"evidence_many: {len(images)} range images but {len(points)} point sets")
    if not images:
        return []
    p = images[0].p
    if any(im.p != p for im in images):
        raise ValueError("evidence_many: the range images must share their parameters")
    sizes = np.array([len(q) for q in points])
    ends = np.cumsum(sizes)
    i, j, r, rows, _ = _pixels(np.concatenate(points) if len(points) > 1 else points[0], p)
    which = np.repeat(np.arange(len(images)), sizes)  # the image each point is tested in
    cand = np.flatnonzero((i >= 0) & (i < rows) & (r < p.max_range_m) & (r > 1.0))
    beam = np.stack([im.row_of for im in images])[which[cand], i[cand]]  # -1 outside the image's beams
    cand, beam = cand[beam >= 0], beam[beam >= 0]
    free, occupied = np.zeros(len(i), bool), np.zeros(len(i), bool)
    cut = np.searchsorted(cand, ends[:-1])  # each image's points are one run of the candidates
    near = np.concatenate([im.near[b, jj] for im, b, jj in zip(images, np.split(beam, cut),
                                                                 np.split(j[cand], cut))])
    rk = r[cand]
    margin = p.margin_m + p.margin_per_m * rk
    free[cand] = near > rk + margin
    occupied[cand] = (near > 0) & (np.abs(near - rk) <= margin)
    return list(zip(np.split(free, ends[:-1]), np.split(occupied, ends[:-1])))
