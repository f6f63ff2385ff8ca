"""Filatov and Krinkin, Table II: one sequence split forward / backward between two agents (the second
plays the same frames in reverse), with per-agent RMSE (own frame and joint frame).

    python experiments/splits.py [--frames 0:800]

Their Table I plays two different sequences at once; dslam simulates one world per dataset, so two
sequences would be two worlds that never meet, and that case is not reproduced. Writes ``splits.md``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import Condition, command_line, extra, fmt, parser, publish, run_conditions  # noqa: E402


def table(s: dict, frames: str, command: str) -> str:
    rows = [f"# One sequence split forward / backward (Filatov and Krinkin, Table II)\n\n`{command}`\n",
            f"Frames {frames}: agent r0 forward, r1 the same frames backward.\n",
            "| agent | ATE own frame [m] | ATE joint [m] | loops in graph |", "|---|---|---|---|"]
    for n, r in s["robots"].items():
        rows.append(f"| {n} | {fmt(r.get('ate_rmse_m'), 3)} | {fmt(r.get('ate_joint_rmse_m'), 3)} | {r.get('loops_in_backend')} |")
    return "\n".join(rows) + "\n"


def main(argv=None) -> None:
    ap = parser(__doc__, "splits")
    ap.add_argument("--frames", default="0:800")
    a = ap.parse_args(argv)
    start, stop = (int(x) for x in a.frames.split(":"))
    cond = Condition(f"fwd_bwd_{start}_{stop}", a.config,
                     [f"robots.0.start={start}", f"robots.0.stop={stop}", f"robots.1.start={start}",
                      f"robots.1.stop={stop}", "robots.1.reverse=true", "mapping.enabled=false"] + extra(a))
    s = run_conditions([cond], a.runs, 1)[cond.name]
    publish(a.out, "splits", table(s, a.frames, command_line()))

if __name__ == "__main__":
    main()
