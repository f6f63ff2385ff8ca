"""Table 1 and Figure 3 of Han et al. 2024: sliding-window optimisation on/off x 2.5D/2D submaps.

    python experiments/ablation.py [--config configs/kitti08_2robots.yaml] [--data KITTI_ROOT]

"Off" is the paper's "traditional global optimizer" (``backend: global``); "2D" sends the 2D occupancy
submaps instead of the 2.5D height grids. Per condition: mapping error on five landmark pairs (r0's map)
and its mean, per-robot localisation error (joint-frame ATE) and mean, loops accepted and false, next to
the paper's row. Writes ``ablation.md`` and ``ablation.png`` (both robots in the shared frame).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from common import Condition, command_line, executor, extra, fmt, parser, publish, run_conditions  # noqa: E402
from plots import shared_frame_panels, step_time_panels  # noqa: E402

CONDITIONS = [  # (name, sliding window, 2.5D, the paper's row: mapping AE, localisation AE)
    ("global_2d", False, False, "0.31 / 4.84"),
    ("sw_2d", True, False, "0.15 / 2.18"),
    ("global_25d", False, True, "0.13 / 1.22"),
    ("sw_25d", True, True, "0.08 / 0.57"),
]


def conditions(config: Path, extra: list[str]) -> list[Condition]:
    out = []
    for name, sw, d25, _ in CONDITIONS:
        o = [f"backend.kind={'sliding_window' if sw else 'global'}", f"comm.send=[{'2.5d' if d25 else '2d'}]"]
        out.append(Condition(name, config, o + extra))
    return out


def table(summaries: dict, command: str) -> str:
    rows = [f"# Ablation (Table 1 of Han et al. 2024)\n\n`{command}`\n",
            "| SWO | 2.5D | landmark pairs 1-5 [m] | mapping AE [m] | localisation per robot [m] "
            "| localisation AE [m] | loops accepted / false | paper: mapping AE / localisation AE [m] |",
            "|" + "---|" * 8]
    for name, sw, d25, paper in CONDITIONS:
        s = summaries.get(name)
        if s is None:
            continue
        ref = next(iter(s["robots"]))
        lm = s.get("map", {}).get(ref, {}).get("landmarks", {})
        pairs = " / ".join(fmt(p["error_m"]) for p in lm.get("pairs", [])) or "n/a"
        ates = {n: r.get("ate_joint_rmse_m") for n, r in s["robots"].items()}
        known = ([v for v in ates.values() if v is not None]
                 if all(v is not None for v in ates.values()) else [])
        loops = s.get("loops", {})
        rows.append(f"| {'yes' if sw else 'no'} | {'yes' if d25 else 'no (2D)'} | {pairs} | "
                    f"{fmt(lm.get('mean_error_m'))} | "
                    + ", ".join(f"{n} {fmt(v)}" for n, v in ates.items())
                    + f" | {fmt(np.mean(known) if known else None)} | "
                    f"{loops.get('accepted', 'n/a')} / {loops.get('false_positive', 'n/a')} | {paper} |")
    rows.append("\nThe paper's rows are on real KITTI-08 with three robots; ours on the config named above, "
                "localisation error being the joint-frame ATE. \"n/a\": the robot never joined the shared "
                "frame (no loop of its own accepted), so the team has no joint result; the landmark pairs "
                "of such a run measure the reference robot's map alone. ![](ablation.png)\n")
    rows += ["## Figure 4: back-end time per step, the four conditions\n",
             "| SWO | 2.5D | steps per robot | mean [ms] | last 10 % of steps, mean [ms] |", "|" + "---|" * 5]
    for name, sw, d25, _ in CONDITIONS:
        t = summaries.get(name, {}).get("timing", {}).get("backend_step_ms", {})
        per = {n: v["series"] for n, v in t.items() if isinstance(v, dict) and v.get("series")}
        if per:
            rows.append(f"| {'yes' if sw else 'no'} | {'yes' if d25 else 'no (2D)'} | "
                        + ", ".join(f"{n} {len(v)}" for n, v in per.items()) + " | "
                        + ", ".join(f"{n} {fmt(np.mean(v))}" for n, v in per.items()) + " | "
                        + ", ".join(f"{n} {fmt(np.mean(v[-max(1, len(v) // 10):]))}"
                                    for n, v in per.items()) + " |")
    rows.append("\nTimed inside the runs, which ran two at a time on the two cores: compare within a row's "
                "run, and see backend_timing.md for the same inputs replayed into each back end. "
                "![](ablation_steps.png)\n")
    return "\n".join(rows)


def plot(root: Path, path: Path) -> None:
    shared_frame_panels({f"SWO {'on' if sw else 'off'}, {'2.5D' if d25 else '2D'}": root / name
                         for name, sw, d25, _ in CONDITIONS}, path)


def main(argv=None) -> None:
    a = parser(__doc__, "ablation").parse_args(argv)
    summaries = run_conditions(conditions(a.config, extra(a)), a.runs, executor(a))
    publish(a.out, "ablation", table(summaries, command_line()))
    plot(a.runs, a.out / "ablation.png")
    step_time_panels({f"SWO {'on' if sw else 'off'}, {'2.5D' if d25 else '2D'}": summaries[name]
                      for name, sw, d25, _ in CONDITIONS if name in summaries}, a.out / "ablation_steps.png")

if __name__ == "__main__":
    main()
