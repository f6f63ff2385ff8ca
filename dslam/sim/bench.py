"""Rendering throughput of a dataset (scans per second), for the simulator benchmark."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from dslam.core.frame import PointLabel


@dataclass
class RenderBench:
    frames: int
    median_ms: float
    mean_ms: float
    p95_ms: float
    points_mean: float
    dynamic_share: float

    @property
    def scans_per_s(self) -> float:
        return 1000.0 / self.mean_ms

    def as_text(self) -> str:
        return (f"{self.frames} scans: median {self.median_ms:.1f} ms ({1000 / self.median_ms:.1f} scans/s), "
                f"mean {self.mean_ms:.1f} ms ({self.scans_per_s:.1f} scans/s), p95 {self.p95_ms:.1f} ms, "
                f"{self.points_mean:.0f} points a scan, {100 * self.dynamic_share:.2f}% dynamic")


def bench_render(ds, frames: int = 200) -> RenderBench:
    idx = np.linspace(0, len(ds) - 1, min(frames, len(ds))).astype(int)
    ds.frame(int(idx[0]))  # warm-up
    times, pts, dyn = [], [], []
    for i in idx:
        t = time.perf_counter()
        f = ds.frame(int(i))
        times.append(time.perf_counter() - t)
        pts.append(len(f.points))
        dyn.append(0 if f.labels is None else int((f.labels == PointLabel.DYNAMIC).sum()))
    ms = np.array(times) * 1000
    return RenderBench(len(idx), float(np.median(ms)), float(ms.mean()), float(np.percentile(ms, 95)),
                       float(np.mean(pts)), float(np.sum(dyn) / max(1, np.sum(pts))))
