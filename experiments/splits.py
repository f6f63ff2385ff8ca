"""Filatov and Krinkin, Tables I and II, with per-agent RMSE (own frame and joint frame).

    python experiments/splits.py [--frames 0:800] [--other 00]

Table II: one sequence split between two agents, r1 playing r0's frames backwards. Table I: two different
sequences played at once, r0 on the config's sequence, r1 on ``--other`` (a simulated KITTI ground truth
beside the config's, a KITTI sequence with ``--data``, or, on a procedural route, the same route in another
city). KITTI's sequences have no common frame, so the simulator builds one world per sequence and the agents
never meet (their MIT sequences shared a building): Table I here measures that two independent agents keep
their single-agent accuracy and accept no false loop between places that differ. Writes ``splits.md``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import Condition, command_line, executor, extra, fmt, parser, publish, run_conditions  # noqa: E402

PAPER_I = "0.045-0.361 m over 76-145 m (six MIT sequences)"
PAPER_II = "forward 0.033-0.311 m, backward 0.021-0.272 m over 62-94 m"


def other_dataset(config: Path, other: str, data: Path | None) -> dict:
    """The dataset section of r1's own sequence ``other``."""
    from dslam.config import load_config

    if data is not None:
        return {"kind": "kitti", "kitti": {"root": str(Path(data).resolve()), "sequence": other}}
    ds = load_config(config).dataset.model_dump(mode="json")
    sim = ds["sim"]
    if sim["trajectory"] == "procedural":
        sim["world"]["seed"] += 1  # another city along the same route
        return ds
    folder = Path(sim["trajectory"]).parent
    sim["trajectory"], sim["times"] = str(folder / f"{other}.txt"), str(folder / f"{other}_times.txt")
    return ds  # the calibration stays: the simulation only needs its axes


def _rows(s: dict) -> list[str]:
    out = []
    for n, r in s["robots"].items():
        out.append(f"| {n} | {fmt(r.get('length_m'), 0)} | {fmt(r.get('ate_rmse_m'), 3)} | "
                   f"{fmt(r.get('odometry_ate_rmse_m'), 3)} | {fmt(r.get('ate_joint_rmse_m'), 3)} | "
                   f"{r.get('loops_in_backend')} |")
    return out


def table(split: dict, pair: dict | None, frames: str, other: str, command: str) -> str:
    head = ["| agent | distance [m] | ATE own frame [m] | odometry ATE [m] | ATE joint [m] "
            "| loops in graph |", "|---|---|---|---|---|---|"]
    rows = [f"# Split and independent agents (Filatov and Krinkin, Tables I and II)\n\n`{command}`\n",
            f"## Table II: one sequence, frames {frames}, r0 forward and r1 backward\n", *head, *_rows(split),
            f"\nPaper (MIT, 2D laser): {PAPER_II}.\n"]
    if pair is not None:
        loops = pair.get("loops", {})
        rows += [f"## Table I: two sequences at once, r0 on the config's, r1 on {other}, "
                 f"frames {frames} each\n",
                 *head, *_rows(pair),
                 f"\nLoops between the two places: {loops.get('candidates', 'n/a')} candidates verified, "
                 f"{loops.get('accepted', 'n/a')} accepted, "
                 f"{loops.get('false_positive', 'n/a')} false (every one would be false). "
                 f"Paper (MIT, 2D laser, agents meeting): {PAPER_I}.\n"]
    return "\n".join(rows)


def main(argv=None) -> None:
    ap = parser(__doc__, "splits")
    ap.add_argument("--frames", default="0:800")
    ap.add_argument("--other", default="00", help="r1's sequence in Table I")
    ap.add_argument("--no-table-1", dest="table_1", action="store_false")
    a = ap.parse_args(argv)
    start, stop = (int(x) for x in a.frames.split(":"))
    frames = [f"robots.0.start={start}", f"robots.0.stop={stop}", f"robots.1.start={start}",
              f"robots.1.stop={stop}", "mapping.enabled=false"]
    conds = [Condition(f"fwd_bwd_{start}_{stop}", a.config, frames + ["robots.1.reverse=true"] + extra(a))]
    if a.table_1:
        own = json.dumps(other_dataset(a.config, a.other, a.data))
        conds.append(Condition(f"two_sequences_{a.other}_{start}_{stop}", a.config,
                               frames + ["robots.1.reverse=false", f"robots.1.dataset={own}"] + extra(a)))
    s = run_conditions(conds, a.runs, executor(a))
    publish(a.out, "splits", table(s[conds[0].name], s.get(conds[-1].name) if a.table_1 else None, a.frames,
                                   a.other, command_line()))


if __name__ == "__main__":
    main()
