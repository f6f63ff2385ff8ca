"""Figure 4 of Han et al. 2024: back-end time per optimisation step against keyframe index, for the sliding
window and the global baselines, on one run's real inputs; plus each back end's joint-frame ATE.

    python experiments/backend_timing.py --config configs/kitti08_2robots.yaml

The robots run once (sliding window; ``--run`` takes a finished run instead); every robot's back-end
inputs (keyframes, PCM-accepted loops with peers and its own, removals) are then replayed, in order, into
a fresh sliding window alone (the paper's), the sliding window with its global pass (dslam's default), a
global iSAM2 and a global batch Levenberg-Marquardt, so all solve exactly the same problem step for
step. Writes ``backend_timing.md`` and ``backend_timing.png`` into ``--out``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from dslam.backend import GlobalGraph, SlidingWindow, Solver  # noqa: E402
from dslam.backend.replay import replay  # noqa: E402
from dslam.cli.rich_progress import RichProgress  # noqa: E402
from dslam.config import load_config  # noqa: E402
from dslam.core.geometry import reanchor  # noqa: E402
from dslam.eval.joint import joint_ate  # noqa: E402
from dslam.pipeline import Pipeline  # noqa: E402
from dslam.results import read_run  # noqa: E402


def back_ends(cfg):
    b = cfg.backend
    sw = b.sliding_window
    return {
        "sliding window alone (iSAM2, 10 kf)":
            lambda: SlidingWindow(sw.model_copy(update={"global_pass": False})),
        "sliding window + global pass": lambda: SlidingWindow(sw.model_copy(update={"global_pass": True})),
        "global iSAM2": lambda: GlobalGraph(b.global_graph.model_copy(update={"solver": Solver.ISAM2})),
        "global LM (batch)": lambda: GlobalGraph(b.global_graph.model_copy(update={"solver": Solver.LM})),
    }


def read_replayable(folder: Path):
    """The run in ``folder``, which must have a back end and the truth for every robot (else SystemExit)."""
    run = read_run(folder)
    missing = [n for n, r in run.robots.items() if n not in run.truth or r.backend is None]
    if missing or not run.robots:
        raise SystemExit(f"{folder}: no back end or no truth for {missing or 'any robot'}")
    return run


def replayed(r, backend, reference: str):
    """Robot result ``r`` as if its run had used ``backend``: its recorded back-end inputs replayed into
    it."""
    replay(r.backend.events, backend)
    backend.finish()
    est = backend.trajectory()
    kf = r.keyframes
    corrected = reanchor(r.odometry, kf.frame_index, kf.T_odom_lidar, np.array([est[int(k)] for k in kf.ids]))
    T = np.eye(4) if r.name == reference else backend.frame_transform(reference)
    T_ref_own = None if T is None else (T if r.name == reference else np.linalg.inv(T))
    return dataclasses.replace(r, corrected=corrected, T_reference_own=T_ref_own), backend


def run(config: Path, overrides: list[str], out: Path, folder: Path | None = None) -> dict:
    """Run the robots (or take the finished run in ``folder``, with the config it ran with) and replay their
    inputs into each back end."""
    if folder is not None:
        cfg = load_config(folder / "config.yaml", overrides)
    else:
        cfg = load_config(config, overrides + ["backend.kind=sliding_window"])
        folder = out / "run_backend_timing"
        Pipeline(cfg, folder, RichProgress()).run()
    recorded, results = read_run(folder), {}
    for label, make in back_ends(cfg).items():
        robots, backends = {}, {}
        for name, r in recorded.robots.items():
            robots[name], backends[name] = replayed(r, make(), recorded.reference)
        joint = joint_ate(dataclasses.replace(recorded, robots=robots)).get("backend", {})
        results[label] = {n: {"ms": np.array(b.step_ms), "kf": np.array(b.step_keyframes),
                              "ate_joint": joint.get(n)}
                          for n, b in backends.items()}
    return results


def table(results: dict, command: str) -> str:
    rows = ["| back end | robot | steps | mean [ms] | median [ms] | p99 [ms] "
            "| last 10 % of steps, mean [ms] | total [s] | ATE joint [m] |",
            "|---|---|---|---|---|---|---|---|---|"]
    for label, robots in results.items():
        for name, r in robots.items():
            ms = r["ms"]
            tail = ms[int(0.9 * len(ms)):]
            ate = "n/a" if r["ate_joint"] is None else f"{r['ate_joint']:.3f}"
            rows.append(f"| {label} | {name} | {len(ms)} | {ms.mean():.2f} | {np.median(ms):.2f} | "
                        f"{np.percentile(ms, 99):.2f} | {tail.mean():.2f} | {ms.sum() / 1000:.2f} | {ate} |")
    return (f"# Back-end step time (Figure 4 of Han et al. 2024)\n\n`{command}`\n\n" + "\n".join(rows) +
            "\n\nOne step is one keyframe or one loop added (or removed); times include reading the estimate "
            "back. Same inputs for every back end (replayed from the run).\n\n![](backend_timing.png)\n")


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(next(iter(results.values())))
    fig, axes = plt.subplots(1, len(names), figsize=(6 * len(names), 4), squeeze=False)
    for ax, name in zip(axes[0], names):
        for label, robots in results.items():
            ax.plot(robots[name]["kf"], robots[name]["ms"], ".", ms=2, label=label)
        ax.set(title=name, xlabel="own keyframes in the graph", ylabel="step time [ms]", yscale="log")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, markerscale=4)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=Path("configs/kitti08_2robots.yaml"))
    ap.add_argument("--set", dest="overrides", action="append", default=[], help="dotted.key=value")
    ap.add_argument("--out", type=Path, default=Path("experiments/results"))
    ap.add_argument("--run", type=Path, help="replay this finished run instead of running the robots")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    results = run(a.config, a.overrides, a.out, a.run)
    command = "python experiments/backend_timing.py --config " + str(a.config) + "".join(
        f" --set {o}" for o in a.overrides) + (f" --run {a.run}" if a.run else "")
    (a.out / "backend_timing.md").write_text(table(results, command))
    plot(results, a.out / "backend_timing.png")
    print((a.out / "backend_timing.md").read_text())


if __name__ == "__main__":
    main()
