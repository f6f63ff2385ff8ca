"""PNG plots of estimated trajectories over ground truth (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _top_view(ax, title: str) -> None:
    ax.set_title(title)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def _figure(path: str | Path, figsize):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=figsize)
    return path, fig, ax


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_trajectories(path: str | Path, tracks: dict[str, tuple[np.ndarray, np.ndarray | None]],
                      title: str) -> Path:
    """Top view (x-y) of each robot's estimate and its ground truth, one panel each: with a truth the estimate
    comes SE(3)-aligned to it, without one it is in the robot's own odometry frame, and the legend says
    which."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = len(tracks)
    fig, axes = plt.subplots(1, n, figsize=(6 * n, 6), squeeze=False)
    for ax, (name, (est, gt)) in zip(axes[0], tracks.items()):
        if gt is not None:
            ax.plot(gt[:, 0, 3], gt[:, 1, 3], "k-", lw=1.5, label="ground truth")
        label = "estimate (SE(3)-aligned)" if gt is not None else "estimate (own frame, no ground truth)"
        ax.plot(est[:, 0, 3], est[:, 1, 3], "-", color="tab:red", lw=1.0, label=label)
        ax.plot(est[0, 0, 3], est[0, 1, 3], "go", label="start")
        _top_view(ax, name)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_shared(path: str | Path, est: dict[str, np.ndarray], gt: dict[str, np.ndarray], title: str) -> Path:
    """All robots in the shared frame, over their ground truth where known (``gt`` may lack robots, or be
    empty), in one panel (no alignment applied)."""
    path, fig, ax = _figure(path, (8, 8))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, name in enumerate(sorted(est)):
        c = colours[k % len(colours)]
        if name in gt:
            ax.plot(gt[name][:, 0, 3], gt[name][:, 1, 3], "-", color="k", lw=2.0, alpha=0.35)
        ax.plot(est[name][:, 0, 3], est[name][:, 1, 3], "-", color=c, lw=1.0, label=f"{name} estimate")
        ax.plot(est[name][0, 0, 3], est[name][0, 1, 3], "o", color=c, ms=4)
    if gt:
        ax.plot([], [], "-", color="k", alpha=0.35, lw=2.0, label="ground truth")
    _top_view(ax, title if gt else f"{title} (no ground truth)")
    return _save(fig, path)


def plot_step_times(path: str | Path, timing: dict, title: str) -> Path:
    """Back-end time per optimisation step against the number of own keyframes (Figure 4 of Han 2024)."""
    path, fig, ax = _figure(path, (8, 4))
    for name, t in timing.items():
        if isinstance(t, dict) and t.get("series"):
            ax.plot(t["keyframes"], t["series"], ".", ms=2, label=f"{name} ({timing.get('kind', '')})")
    ax.set(xlabel="own keyframes in the graph", ylabel="step time [ms]", yscale="log", title=title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


def plot_map_growth(path: str | Path, maps: dict, title: str) -> Path:
    """Global-map points against distance driven, per robot (``summary.json`` -> ``map.*.growth``)."""
    path, fig, ax = _figure(path, (7, 4))
    for name, m in maps.items():
        g = m.get("growth", [])
        if g:
            ax.plot([p["distance_m"] for p in g], [p["map_points"] / 1e6 for p in g], "o-",
                    label=f"{name}: own points")
    ax.set(xlabel="distance driven [m]", ylabel="map points [millions]", title=title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)
