"""Table 2 style repeatability (Han et al. 2024): several trajectory segments and world seeds, the mean,
variance and 95 % confidence interval (Student t) of the robots' joint-frame ATE.

    python experiments/repeatability.py [--lengths 300,400,500] [--seeds 0,1]

Segments of KITTI-08: r0 from frame 0 and r1 from frame 1600, both ``length`` frames long (r1 drives back
over r0's streets); each seed rebuilds the simulated city differently. Writes ``repeatability.md``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from common import Condition, command_line, executor, extra, parser, publish, run_conditions  # noqa: E402
from scipy import stats  # noqa: E402

PAPER = "mean 0.5497 m, variance 0.0237, 95 % CI [0.4396, 0.6597] (10 segments x 3 robots)"


def conditions(config: Path, lengths: list[int], seeds: list[int], r1_start: int,
               extra: list[str]) -> list[Condition]:
    return [Condition(f"len{n}_seed{s}", config,
                      ["robots.0.start=0", f"robots.0.stop={n}", f"robots.1.start={r1_start}",
                       f"robots.1.stop={r1_start + n}", f"dataset.sim.world.seed={s}"] + extra)
            for n in lengths for s in seeds]


def table(summaries: dict, command: str) -> str:
    rows = [f"# Repeatability (Table 2 of Han et al. 2024)\n\n`{command}`\n", "| segment | " +
            " | ".join(sorted(next(iter(summaries.values()))["robots"])) + " | mean |", ""]
    names = sorted(next(iter(summaries.values()))["robots"])
    rows[2] = "|" + "---|" * (len(names) + 2)
    errs = []
    for cond, s in summaries.items():
        v = [s["robots"][n].get("ate_joint_rmse_m") for n in names]
        errs += [x for x in v if x is not None]
        known = [x for x in v if x is not None]
        rows.append(f"| {cond} | " + " | ".join("n/a" if x is None else f"{x:.3f}" for x in v) +
                    f" | {np.mean(known):.3f} |" if known else f"| {cond} | n/a |")
    e = np.array(errs)
    if len(e) > 1:
        lo, hi = stats.t.interval(0.95, len(e) - 1, loc=e.mean(), scale=stats.sem(e))
        rows.append(f"\n{len(e)} robot runs: mean {e.mean():.4f} m, variance {e.var(ddof=1):.4f}, "
                    f"95 % confidence interval [{lo:.4f}, {hi:.4f}]. Paper: {PAPER}.")
    return "\n".join(rows) + "\n"


def main(argv=None) -> None:
    ap = parser(__doc__, "repeatability")
    ap.add_argument("--lengths", default="300,400,500")
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--r1-start", type=int, default=1600)
    a = ap.parse_args(argv)
    conds = conditions(a.config, [int(x) for x in a.lengths.split(",")], [int(x) for x in a.seeds.split(",")],
                       a.r1_start, ["eval.plot=false", "mapping.enabled=false"] + extra(a))
    summaries = run_conditions(conds, a.runs, executor(a))
    publish(a.out, "repeatability", table({c.name: summaries[c.name] for c in conds}, command_line()))

if __name__ == "__main__":
    main()
