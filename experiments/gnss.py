"""The GNSS-prior mode and its effect (Han et al. 2024 initialise their robots with RTK).

    python experiments/gnss.py [--config configs/kitti08_2robots.yaml] [--data KITTI_ROOT]

Conditions, in the order they run: no GNSS (the demo, shared through the cache); simulated RTK fixes
(3 cm / 6 cm) and a standard receiver (1.5 m / 3 m) with the loops; no GNSS with the submaps carrying the
back end's estimate (``comm.pose=estimate``, what the GNSS runs send: a peer's corrected path, so that one
rigid frame transform places it) instead of the odometry pose; RTK and the standard receiver with each
fix tied to its keyframe's settled pose (``comm.pose=settled``: the keyframe re-sent ``comm.settle_after``
keyframes later, as the sender's back end then estimates it, every pose in the frame where GNSS first
placed ENU); RTK with the odometry pose (a peer's raw
path on one rigid transform); RTK and the standard receiver without loops. The GNSS runs leave the global
map out (it does not feed back into the trajectories). Writes ``gnss.md`` and ``gnss.png`` (trajectories in
the shared frame).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import Condition, command_line, executor, extra, fmt, parser, publish, run_conditions  # noqa: E402
from plots import shared_frame_panels  # noqa: E402

RTK = ["gnss.simulate=true", "gnss.sigma_h_m=0.03", "gnss.sigma_v_m=0.06"]
STANDARD = ["gnss.simulate=true", "gnss.sigma_h_m=1.5", "gnss.sigma_v_m=3.0"]
# the GNSS runs leave the global map out; one KISS-ICP thread each, so that two run side by side
LEAN = ["mapping.enabled=false", "odometry.registration.max_num_threads=1"]
ESTIMATE, ODOMETRY, SETTLED = ["comm.pose=estimate"], ["comm.pose=odometry"], ["comm.pose=settled"]
CONDITIONS = {  # name: (label, overrides)
    "sw_25d": ("no GNSS, loops, odometry sent (the demo)",
               ["backend.kind=sliding_window", "comm.send=[2.5d]"]),
    "gnss_rtk": ("RTK + loops, estimate sent", RTK + LEAN + ESTIMATE),
    "gnss_standard": ("standard GNSS + loops, estimate sent", STANDARD + LEAN + ESTIMATE),
    "gnss_rtk_settled": ("RTK + loops, settled poses sent (anchored to ENU)", RTK + LEAN + SETTLED),
    "gnss_standard_settled": ("standard GNSS + loops, settled poses sent (anchored to ENU)",
                              STANDARD + LEAN + SETTLED),
    "loops_estimate": ("no GNSS, loops, estimate sent", LEAN + ESTIMATE),
    "gnss_rtk_odompose": ("RTK + loops, odometry sent", RTK + LEAN + ODOMETRY),
    "gnss_rtk_noloops": ("RTK, no loops", RTK + LEAN + ESTIMATE + ["loops.enabled=false"]),
    "gnss_standard_noloops": ("standard GNSS, no loops",
                              STANDARD + LEAN + ESTIMATE + ["loops.enabled=false"]),
}


def conditions(config: Path, extra: list[str]) -> list[Condition]:
    return [Condition(name, config, o + extra) for name, (_, o) in CONDITIONS.items()]


def _per_robot(s: dict, key: str, digits: int = 2) -> str:
    return ", ".join(f"{n} {fmt(r.get(key), digits)}" for n, r in s["robots"].items())


def table(summaries: dict, command: str) -> str:
    rows = [f"# GNSS-prior mode\n\n`{command}`\n",
            "| condition | ATE joint [m] | odometry placed alike, joint [m] | ATE own frame [m] "
            "| joined shared frame at [s] | loops accepted / false | back-end step mean [ms] |",
            "|" + "---|" * 7]
    for name, (label, _) in CONDITIONS.items():
        s = summaries.get(name)
        if s is None:
            continue
        loops = s.get("loops", {})
        steps = s.get("timing", {}).get("backend_step_ms", {})
        step = ", ".join(f"{n} {fmt(steps.get(n, {}).get('mean'))}" for n in s["robots"])
        rows.append(f"| {label} | {_per_robot(s, 'ate_joint_rmse_m')} | "
                    f"{_per_robot(s, 'odometry_ate_joint_rmse_m')} | {_per_robot(s, 'ate_rmse_m')} | "
                    f"{_per_robot(s, 'joined_shared_frame_at_s', 1)} | {loops.get('accepted', 'n/a')} / "
                    f"{loops.get('false_positive', 'n/a')} | {step} |")
    rows.append("\nThe paper initialises its robots with RTK and reports 3.0 / 3.98 m on real KITTI-08 (its "
                "GNSS use is the initial relative pose only). Here the fixes are simulated from the ground "
                "truth (white Gaussian noise, a fix with every scan, none lost), every keyframe's fix "
                "enters the back end and every submap carries its fix; a peer's fixes move `e` (the "
                "default). \"Odometry placed alike\": each robot's odometry with the run's final frame "
                "transform. \"joined at\": the robot clock of the first keyframe placed in the shared "
                "frame (without GNSS a robot joins at its first accepted loop). ![](gnss.png)\n")
    return "\n".join(rows)


def main(argv=None) -> None:
    ap = parser(__doc__, "ablation")
    ap.add_argument("--cached", action="store_true", help="the table of the finished runs only, run nothing")
    a = ap.parse_args(argv)
    summaries = run_conditions(conditions(a.config, extra(a)), a.runs, executor(a), cached_only=a.cached)
    publish(a.out, "gnss", table(summaries, command_line()))
    shared_frame_panels({label: a.runs / n for n, (label, _) in CONDITIONS.items()
                         if n != "gnss_rtk_odompose" and n in summaries}, a.out / "gnss.png")


if __name__ == "__main__":
    main()
