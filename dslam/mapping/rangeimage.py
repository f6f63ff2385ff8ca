"""Spherical range image of one scan, and the see-through test that finds points in space a scan saw free.

A point p (sensor frame of the scan) falls in pixel (elevation, azimuth) of the image; the scan *saw
through* p when the returns around that pixel all lie farther than p by a margin: the beams passed p's
place without hitting anything there. Pixels without a return are unknown (no evidence either way), so
a surface outside the scan's view, or hidden behind something nearer, is never called seen-through.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.ndimage import minimum_filter, minimum_filter1d, uniform_filter


class RangeImageParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    elevation_deg: tuple[float, float] = (-26.0, 4.0)
    elevation_step_deg: float = Field(0.45, gt=0)
    azimuth_step_deg: float = Field(0.4, gt=0)
    neighbourhood: int = Field(1, ge=0, description="pixels each side, rows and columns, that must agree")
    margin_m: float = Field(0.5, ge=0, description="a return must lie this much farther than the point ...")
    margin_per_m: float = Field(0.03, ge=0, description="... plus this much per metre of range")
    max_range_m: float = Field(60.0, gt=0, description="farther points are not tested")
    no_return_m: float = Field(100.0, gt=0, description="beams of a pixel block with no return reached this far")
    dropouts: int = Field(1, ge=0, description="missing returns tolerated in a pixel block (sensor dropouts)")


def _pixels(points: np.ndarray, p: RangeImageParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
    r = np.linalg.norm(points, axis=1)
    el = np.degrees(np.arcsin(np.clip(points[:, 2] / np.maximum(r, 1e-9), -1, 1)))
    az = np.degrees(np.arctan2(points[:, 1], points[:, 0])) % 360.0
    rows = int(np.ceil((p.elevation_deg[1] - p.elevation_deg[0]) / p.elevation_step_deg))
    cols = int(np.ceil(360.0 / p.azimuth_step_deg))
    i = np.floor((el - p.elevation_deg[0]) / p.elevation_step_deg).astype(np.int64)
    j = np.floor(az / p.azimuth_step_deg).astype(np.int64) % cols
    return i, j, r, rows, cols


class RangeImage:
    """Nearest return per pixel of a scan (sensor frame); ``+inf`` where the scan has no return."""

    def __init__(self, points: np.ndarray, params: RangeImageParams = RangeImageParams()):
        self.p = params
        i, j, r, self.rows, self.cols = _pixels(points, params)
        ok = (i >= 0) & (i < self.rows) & (r > 0.5)
        img = np.full(self.rows * self.cols, np.inf, np.float32)
        np.minimum.at(img, i[ok] * self.cols + j[ok], r[ok].astype(np.float32))
        img = img.reshape(self.rows, self.cols)
        # Around each pixel (a block of neighbourhood pixels each side, wrapping in azimuth): with at most
        # `dropouts` pixels missing, the nearest return; in a block with no return at all on beam rows
        # (sky, or nothing within range), the beams went far; in a block of mixed known and unknown
        # pixels, no evidence (0, nearer than anything).
        size = (2 * params.neighbourhood + 1,) * 2
        mode = ("nearest", "wrap")
        unknown = ~np.isfinite(img)
        missing = np.rint(uniform_filter(unknown.astype(np.float32), size=size, mode=mode) * size[0] * size[1])
        nearest = minimum_filter(img, size=size, mode=mode)
        beam_rows = minimum_filter1d((~unknown).any(axis=1).astype(np.uint8), size[0], mode="nearest") > 0
        near = np.where(missing <= params.dropouts, nearest, 0.0)
        far = (missing >= size[0] * size[1]) & beam_rows[:, None]
        self.near = np.where(far, params.no_return_m, near).astype(np.float32)

    def seen_through(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: points (N, 3, this scan's sensor frame) whose place the scan saw free."""
        i, j, r, _, _ = _pixels(points, self.p)
        ok = (i >= 0) & (i < self.rows) & (r < self.p.max_range_m) & (r > 1.0)
        out = np.zeros(len(points), bool)
        near = self.near[i[ok], j[ok]]
        out[ok] = near > r[ok] + self.p.margin_m + self.p.margin_per_m * r[ok]
        return out
