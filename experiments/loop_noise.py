"""The loop factors' noise from measured residuals: every accepted loop of a run against the truth, and
the back end replayed on the run's inputs with the old and the measured sigmas.

    python experiments/loop_noise.py [--runs results/experiments/presets/demo_ideal,...demo_kitti]

Per run and kind of loop (between robots, along a robot's own path): the RMS and the robust sigma
(1.4826 x MAD) of the residual inv(T_true) T_loop in roll, pitch, yaw (rad) and x, y, z (m), the
residual expressed in the older keyframe's frame. Then each robot's recorded back-end inputs replayed
into the sliding window alone and with its global pass, with the sigmas before issue 16 and with the
default ones: own-frame and joint ATE. Loops and odometry do not depend on the back end, so a replay is
the run the robots would have made with those sigmas (their maps aside). Writes ``loop_noise.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from backend_timing import replayed  # noqa: E402
from common import RESULTS, RUNS, command_line, fmt, publish  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from dslam.backend import SlidingWindow, SlidingWindowParams  # noqa: E402
from dslam.core.geometry import inv  # noqa: E402
from dslam.eval.joint import joint_ate, joint_rmse  # noqa: E402
from dslam.eval.loops import gt_kf_poses  # noqa: E402
from dslam.results import read_run  # noqa: E402

BEFORE = [0.01, 0.01, 0.005, 0.1, 0.1, 0.3]  # loop_sigmas until issue 16
AXES = ("roll", "pitch", "yaw", "x", "y", "z")


def residuals(run) -> dict[str, np.ndarray]:
    """(n, 6) residuals (roll, pitch, yaw rad; x, y, z m) of the accepted loops, by kind."""
    out = {"between robots": [], "own path": []}
    for name, r in run.robots.items():
        if r.loops is None or name not in run.truth:
            continue
        gt = gt_kf_poses(r, run.truth[name])
        for peer, loops in r.loops.pcm_loops.items():
            gp = gt if peer == name else gt_kf_poses(run.robots[peer], run.truth[peer])
            for k in r.loops.pcm_accepted.get(peer, []):
                loop = loops[k]
                E = inv(inv(gt[loop.i]) @ gp[loop.j]) @ loop.T_own_peer
                rpy = Rotation.from_matrix(E[:3, :3]).as_euler("xyz")
                out["own path" if peer == name else "between robots"].append(np.r_[rpy, E[:3, 3]])
    return {k: np.array(v).reshape(-1, 6) for k, v in out.items()}


def own_ate(r, truth) -> float:
    """ATE RMSE (m) of a robot's corrected trajectory in its own frame, after one SE(3) alignment."""
    return joint_rmse({r.name: r.corrected}, {r.name: truth.gt_poses})[r.name]


def replays(run) -> dict[str, dict]:
    """Own-frame and joint ATE per robot, per (back end, sigmas)."""
    default = SlidingWindowParams().loop_sigmas
    out = {}
    for sig_label, sig in (("before", BEFORE), ("measured (default)", default)):
        for be_label, global_pass in (("window alone", False), ("window + global pass", True)):
            robots = {}
            for n, r in run.robots.items():
                b = SlidingWindow(SlidingWindowParams(loop_sigmas=sig, global_pass=global_pass))
                robots[n], _ = replayed(r, b, run.reference)
            joint = joint_ate(dataclasses.replace(run, robots=robots))
            out[f"{be_label}, {sig_label}"] = {
                n: {"own": own_ate(robots[n], run.truth[n]), "joint": joint.get("backend", {}).get(n),
                    "odometry_joint": joint.get("odometry", {}).get(n)} for n in robots}
    return out


def table(runs: dict[str, object], command: str) -> str:
    lines = [f"# Loop noise from measured residuals\n\n`{command}`\n",
             "| run | loops | n | " + " | ".join(f"{a} RMS / robust" for a in AXES) + " |",
             "|" + "---|" * 9]
    for label, run in runs.items():
        for kind, a in residuals(run).items():
            if not len(a):
                continue
            rms = np.sqrt((a**2).mean(0))
            rob = 1.4826 * np.median(np.abs(a - np.median(a, 0)), 0)
            lines.append(f"| {label} | {kind} | {len(a)} | "
                         + " | ".join(f"{fmt(m, 3)} / {fmt(s, 3)}" for m, s in zip(rms, rob)) + " |")
    lines += [f"\nSigmas before issue 16: {BEFORE}; the default now: {SlidingWindowParams().loop_sigmas} "
              "(rotation rad x3, translation m x3).\n",
              "| run | back end, loop sigmas | " + " | ".join(
                  f"{n}: own / joint [m]" for n in next(iter(runs.values())).robots) + " |",
              "|---|---|" + "---|" * len(next(iter(runs.values())).robots)]
    for label, run in runs.items():
        results = replays(run)
        for cond, robots in results.items():
            lines.append(f"| {label} | {cond} | " + " | ".join(
                f"{fmt(v['own'])} / {fmt(v['joint'])}" for v in robots.values()) + " |")
        placed = results["window + global pass, measured (default)"]  # odometry in that run's shared frame
        odo = [f"{fmt(own_ate(dataclasses.replace(r, corrected=r.odometry), run.truth[n]))} / "
               f"{fmt(placed[n]['odometry_joint'])}" for n, r in run.robots.items()]
        lines.append(f"| {label} | odometry alone (joint: placed by the default) | " + " | ".join(odo) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = ",".join(str(RUNS / "presets" / f"demo_{p}") for p in ("ideal", "kitti"))
    ap.add_argument("--runs", default=default, help="comma-separated finished runs")
    ap.add_argument("--out", type=Path, default=RESULTS)
    a = ap.parse_args(argv)
    runs = {Path(p).name: read_run(p) for p in a.runs.split(",")}
    publish(a.out, "loop_noise", table(runs, command_line()))


if __name__ == "__main__":
    main()
