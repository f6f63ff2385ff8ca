"""Filatov and Krinkin, Table II: one sequence split forward / backward between two agents (the second
plays the same frames in reverse), with per-agent RMSE (own frame and joint frame).

    python experiments/splits.py [--frames 0:800]

Their Table I plays two different sequences at once; dslam simulates one world per dataset, so two
sequences would be two worlds that never meet, and that case is not reproduced. Writes ``splits.md``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import RESULTS, RUNS, Condition, command_line, data_overrides, fmt, run_conditions  # noqa: E402


def table(s: dict, frames: str, command: str) -> str:
    rows = [f"# One sequence split forward / backward (Filatov and Krinkin, Table II)\n\n`{command}`\n",
            f"Frames {frames}: agent r0 forward, r1 the same frames backward.\n",
            "| agent | ATE own frame [m] | ATE joint [m] | loops in graph |", "|---|---|---|---|"]
    for n, r in s["robots"].items():
        rows.append(f"| {n} | {fmt(r.get('ate_rmse_m'), 3)} | {fmt(r.get('ate_joint_rmse_m'), 3)} | {r.get('loops_in_backend')} |")
    return "\n".join(rows) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=Path("configs/kitti08_2robots.yaml"))
    ap.add_argument("--data", type=Path)
    ap.add_argument("--frames", default="0:800")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--runs", type=Path, default=RUNS / "splits")
    ap.add_argument("--out", type=Path, default=RESULTS)
    a = ap.parse_args(argv)
    start, stop = (int(x) for x in a.frames.split(":"))
    cond = Condition(f"fwd_bwd_{start}_{stop}", a.config,
                     [f"robots.0.start={start}", f"robots.0.stop={stop}", f"robots.1.start={start}",
                      f"robots.1.stop={stop}", "robots.1.reverse=true", "mapping.enabled=false"]
                     + data_overrides(a.data) + a.overrides)
    s = run_conditions([cond], a.runs, 1)[cond.name]
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "splits.md").write_text(table(s, a.frames, command_line()))
    print((a.out / "splits.md").read_text())


if __name__ == "__main__":
    main()
