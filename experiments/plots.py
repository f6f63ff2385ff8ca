"""Figures the experiment scripts share."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def shared_frame_panels(runs: dict[str, Path], path: Path) -> Path:
    """One panel per run folder: every robot's shared-frame estimate over its ground truth."""
    from dslam.eval.trajectory_io import read_tum

    fig, axes = plt.subplots(1, len(runs), figsize=(5 * len(runs), 5), squeeze=False)
    for ax, (title, folder) in zip(axes[0], runs.items()):
        for f in sorted((Path(folder) / "trajectories").glob("*_shared_est.tum")):
            robot = f.name.split("_shared")[0]
            est, _ = read_tum(f)
            gt, _ = read_tum(f.with_name(f"{robot}_shared_gt.tum"))
            ax.plot(gt[:, 0, 3], gt[:, 1, 3], "k-", lw=2, alpha=0.3)
            ax.plot(est[:, 0, 3], est[:, 1, 3], "-", lw=1, label=robot)
        ax.set(title=title, xlabel="x [m]", ylabel="y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def step_time_panels(summaries: dict[str, dict], path: Path) -> Path:
    """Figure 4 of Han et al.: back-end time per step against own keyframes in the graph, one panel per
    robot, one curve per run (the median of the steps at each keyframe count, smoothed over 10 keyframes)."""
    import numpy as np

    robots = sorted({n for s in summaries.values() for n in s.get("robots", {})})
    fig, axes = plt.subplots(1, len(robots), figsize=(6 * len(robots), 4), squeeze=False)
    for ax, robot in zip(axes[0], robots):
        for label, s in summaries.items():
            t = s.get("timing", {}).get("backend_step_ms", {}).get(robot, {})
            if not t.get("series"):
                continue
            k, ms = np.asarray(t["keyframes"]), np.asarray(t["series"])
            xs = np.unique(k)
            med = np.array([np.median(ms[k == x]) for x in xs])
            smooth = np.convolve(med, np.ones(10) / 10, mode="same") if len(med) > 10 else med
            ax.plot(xs, smooth, "-", lw=1.2, label=label)
        ax.set(title=robot, xlabel="own keyframes in the graph", ylabel="step time [ms]", yscale="log")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
