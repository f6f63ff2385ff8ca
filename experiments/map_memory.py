"""What the global map holds in memory, per robot of finished runs: anchors read back into today's layout
(:mod:`dslam.mapping.global_map`: int16 centimetres, a label byte, a byte per removal rule), beside the
bytes the run itself reported (the layout it ran with).

    python experiments/map_memory.py [--runs results/experiments/presets/demo_kitti,...demo_ideal]

Bytes per point of the voxel-filtered map (issue 19's measure: at most 20), per raw point, and MB per
kilometre of the robot's own path. Writes ``map_memory.md``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import RESULTS, RUNS, command_line, publish  # noqa: E402

from dslam.results import read_run  # noqa: E402


def rows(folder: Path) -> list[str]:
    run, summary = read_run(folder), json.loads((folder / "summary.json").read_text())
    out = []
    for name, r in run.robots.items():
        if r.map is None:
            continue
        m, e = r.map.points(), summary["map"][name]
        held, km = m.memory_bytes(), e["growth"][-1]["distance_m"] / 1000
        out.append(f"| {folder.name} | {name} | {m.raw_points()} | {e['map_points']} | "
                   f"{e['memory_mb']:.1f} ({e['memory_mb'] * 2**20 / e['map_points']:.1f}) | "
                   f"{held / 2**20:.1f} ({held / e['map_points']:.1f}) | {held / m.raw_points():.2f} | "
                   f"{held / 2**20 / km:.1f} |")
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = ",".join(str(RUNS / "presets" / f"demo_{p}") for p in ("kitti", "ideal"))
    ap.add_argument("--runs", default=default, help="comma-separated finished runs")
    ap.add_argument("--out", type=Path, default=RESULTS)
    a = ap.parse_args(argv)
    lines = [f"# The global map's memory\n\n`{command_line()}`\n",
             "| run | robot | raw points | map points | as run: MB (bytes a map point) | today's layout: MB "
             "(bytes a map point) | bytes a raw point | MB per km |", "|" + "---|" * 8]
    for p in a.runs.split(","):
        lines += rows(Path(p))
    lines.append("\nThe same anchors in both columns: the run's points, read back into today's layout.\n")
    publish(a.out, "map_memory", "\n".join(lines))


if __name__ == "__main__":
    main()
