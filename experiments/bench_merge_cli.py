"""``dslam merge-grids`` as a whole command (start-up, reading, merging, writing) on a 540 x 540 pair cut
from the Intel map (``../shared/grid_maps/intel.txt``: window B overlapping A by about 60 %, turned by
30 degrees), against the same command at another commit, side by side in one run and alternating.

    python experiments/bench_merge_cli.py [--baseline REV] [--reps 7]

``--baseline`` checks REV out into a temporary git worktree and runs its ``dslam`` with this
environment's Python. Wall seconds of the command (median, min) and the merge's own seconds (the JSON's
``seconds``). Writes ``bench_merge_cli.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from common import RESULTS, ROOT, command_line, publish, worktree  # noqa: E402
from merge_trials import make_trial  # noqa: E402

from dslam.io.grid_files import TEXT_FREE, TEXT_OCCUPIED, TEXT_UNKNOWN, read_grid  # noqa: E402
from dslam.merge.grid import Cell  # noqa: E402

INTEL = ROOT.parent / "shared" / "grid_maps" / "intel.txt"
COMMAND = ["-m", "dslam.cli.main", "merge-grids"]


def write_text_grid(path: Path, cells: np.ndarray) -> Path:
    v = np.select([cells == Cell.OCCUPIED, cells == Cell.FREE], [TEXT_OCCUPIED, TEXT_FREE], TEXT_UNKNOWN)
    path.write_text("\n".join(" ".join(map(str, row)) for row in v) + "\n")
    return path


def pair(folder: Path) -> tuple[Path, Path]:
    trial = make_trial(read_grid(INTEL), np.random.default_rng(3), size=(540, 540), overlap=0.6,
                       theta=np.radians(30))
    return write_text_grid(folder / "a.txt", trial.a.cells), write_text_grid(folder / "b.txt", trial.b.cells)


def timed(code: Path, a: Path, b: Path, out: Path) -> tuple[float, float, tuple[float, float, float]]:
    """Wall seconds of the whole command run from checkout ``code``, the merge's own seconds and the
    transform it found (dx, dy cells; theta degrees)."""
    env = {**os.environ, "PYTHONPATH": str(code)}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, *COMMAND, str(a), str(b), "--out", str(out)], check=True, env=env,
                   cwd=code, capture_output=True)
    wall = time.perf_counter() - t0
    merged = json.loads((out / "merged.json").read_text())
    t = merged["transform"]
    return wall, merged["seconds"], (t["dx_cells"], t["dy_cells"], t["theta_deg"])


def table(baseline: str | None, reps: int, command: str) -> str:
    with tempfile.TemporaryDirectory() as tmp, worktree(baseline, Path(tmp) / "base") as base:
        tmp = Path(tmp)
        a, b = pair(tmp)
        codes = {"this checkout": ROOT} | ({f"at {baseline}": base} if base is not None else {})
        times = {k: [] for k in codes}
        for _ in range(reps):
            for label, code in codes.items():
                times[label].append(timed(code, a, b, tmp / "out"))
    rows = [f"# dslam merge-grids as a whole command\n\n`{command}`\n",
            f"A 540 x 540 pair cut from the Intel map (B turned by 30 degrees), {reps} runs each, "
            "alternating.\n",
            "| code | command median [s] | command min [s] | merge median [s] | transform (dx, dy cells; "
            "theta deg) |", "|---|---|---|---|---|"]
    for label, t in times.items():
        w, m = np.array([x[:2] for x in t]).T
        found = sorted({tuple(round(v, 2) for v in x[2]) for x in t})  # one, unless runs disagree
        rows.append(f"| {label} | {np.median(w):.2f} | {w.min():.2f} | {np.median(m):.2f} | "
                    f"{'; '.join(str(f) for f in found)} |")
    if baseline:
        w0, w1 = (np.median([x[0] for x in t]) for t in times.values())
        rows.append(f"\nRatio of the medians, this checkout to {baseline}: "
                    f"{w0 / w1:.2f}.")
    return "\n".join(rows) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", help="a git revision to time beside this checkout")
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--out", type=Path, default=RESULTS)
    a = ap.parse_args(argv)
    publish(a.out, "bench_merge_cli", table(a.baseline, a.reps, command_line()))


if __name__ == "__main__":
    main()
