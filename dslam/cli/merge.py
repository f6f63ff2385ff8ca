"""``dslam merge-grids``: read two grids, estimate, write the merged PNG and the transform (JSON)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from dslam.core.errors import ConfigError
from dslam.io.grid_files import read_grid, write_rgb_png
from dslam.merge.methods import MergeParams, estimate
from dslam.merge.objectives import acceptance_index, picture_distance
from dslam.merge.tbm import CONFLICT, merge_maps


def output_paths(out: Path) -> tuple[Path, Path]:
    """The merged map's PNG and its JSON beside it: ``out`` is a ``.png`` path, or a folder (existing, or
    named without a suffix) that gets ``merged.png`` and ``merged.json``."""
    out = Path(out)
    if out.is_dir() or not out.suffix:
        return out / "merged.png", out / "merged.json"
    if out.suffix.lower() != ".png":
        raise ConfigError(f"--out {out}: the merged map is a .png, or give a folder")
    return out, out.with_suffix(".json")


def run_merge(a_path: Path, b_path: Path, method: str, out: Path, resolution: float) -> str:
    png, side = output_paths(out)
    a, b = read_grid(a_path, resolution), read_grid(b_path, resolution)
    t0 = time.perf_counter()
    hyps = estimate(a, b, MergeParams(method=method))
    seconds = time.perf_counter() - t0
    best = hyps[0].T
    merged = merge_maps(a, b, best)
    png.parent.mkdir(parents=True, exist_ok=True)
    write_rgb_png(png, merged.rgb())
    result = {
        "method": method, "seconds": seconds,
        "transform": {"dx_cells": best.dx, "dy_cells": best.dy, "theta_rad": best.theta,
                      "theta_deg": float(np.degrees(best.theta)), "dx_m": best.dx * a.resolution_m,
                      "dy_m": best.dy * a.resolution_m,
                      "convention": ("p_A = R(theta) (p_B - c_B) + c_A + (dx, dy); "
                                     "x = column, y = row, cells")},
        "acceptance_index": acceptance_index(a, b, best), "picture_distance": picture_distance(a, b, best),
        "conflict_cells": int((merged.decide() == CONFLICT).sum()),
        "hypotheses": [{"dx": h.T.dx, "dy": h.T.dy, "theta": h.T.theta, "score": h.score} for h in hyps],
    }
    side.write_text(json.dumps(result, indent=2))
    return (f"{method}: dx {best.dx:.1f}, dy {best.dy:.1f} cells, theta {np.degrees(best.theta):.2f} deg "
            f"in {seconds:.2f} s; acceptance {result['acceptance_index']:.3f}; wrote {png} and {side}")
