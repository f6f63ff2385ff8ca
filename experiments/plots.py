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
