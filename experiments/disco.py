"""The KITTI-08 comparison of Han et al. 2024 with a DiSCo-SLAM-like configuration: Scan Context instead
of RING and a global optimiser instead of the sliding window, against the proposed method.

    python experiments/disco.py [--config configs/kitti08_2robots.yaml] [--data KITTI_ROOT]

Writes ``disco.md`` (per-robot joint-frame ATE of both, the paper's figures beside) and ``disco.png``
(both methods' trajectories in the shared frame). The proposed run is the ablation's ``sw_25d``
condition and is shared with it through the cache.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import Condition, command_line, executor, extra, fmt, parser, publish, run_conditions  # noqa: E402
from plots import shared_frame_panels  # noqa: E402

PAPER = {"sw_25d": ["3.0", "3.98"], "disco": ["4.21", "8.68"]}
LABEL = {"sw_25d": "proposed (RING, sliding window)", "disco": "DiSCo-SLAM-like (Scan Context, global)"}


def conditions(config: Path, extra: list[str]) -> list[Condition]:
    return [Condition("sw_25d", config, ["backend.kind=sliding_window", "comm.send=[2.5d]"] + extra),
            Condition("disco", config,
                      ["backend.kind=global", "comm.send=[2.5d]", "loops.descriptor=scan_context"] + extra)]


def table(summaries: dict, command: str) -> str:
    rows = [f"# KITTI-08: proposed against a DiSCo-SLAM-like configuration\n\n`{command}`\n",
            "| method | ATE joint per robot [m] | loops accepted / false "
            "| paper (real KITTI-08) per robot [m] |",
            "|---|---|---|---|"]
    for name in ("sw_25d", "disco"):
        s = summaries.get(name)
        if s is None:
            continue
        ates = ", ".join(f"{n} {fmt(r.get('ate_joint_rmse_m'))}" for n, r in s["robots"].items())
        loops = s.get("loops", {})
        rows.append(f"| {LABEL[name]} | {ates} | {loops.get('accepted', 'n/a')} / "
                    f"{loops.get('false_positive', 'n/a')} | {' / '.join(PAPER[name])} |")
    return "\n".join(rows) + "\n\n![](disco.png)\n"


def main(argv=None) -> None:
    a = parser(__doc__, "ablation").parse_args(argv)
    summaries = run_conditions(conditions(a.config, extra(a)), a.runs, executor(a))
    publish(a.out, "disco", table(summaries, command_line()))
    shared_frame_panels({LABEL[n]: a.runs / n for n in ("sw_25d", "disco")}, a.out / "disco.png")

if __name__ == "__main__":
    main()
