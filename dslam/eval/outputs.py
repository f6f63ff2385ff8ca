"""What a results folder shows a person, made from the run's results: trajectory files (TUM and KITTI, for
evo), map exports, plots and ``summary.md`` (every file: docs/outputs.md)."""

from __future__ import annotations

import csv
import json
import logging
from pathlib import Path

import numpy as np

from dslam.eval.bandwidth import bandwidth_table
from dslam.eval.joint import shared_frame_tracks
from dslam.eval.map_summary import write_map_exports
from dslam.eval.plots import plot_map_growth, plot_shared, plot_step_times, plot_trajectories
from dslam.eval.summary import robots_table, team_table
from dslam.eval.team_records import LOOP_COLUMNS, accepted_loops, frames_record
from dslam.eval.trajectory_io import write_trajectory
from dslam.results.records import Run

log = logging.getLogger(__name__)


def write_exports(out: Path, run: Run, maps: bool = True) -> None:
    """Trajectories (own frame, the shared frame; ground truth where known), ``frames.json``, ``loops.csv``
    and map files: none needs ground truth, and all are written before evaluation, so a failing evaluation
    loses none of them."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "frames.json").write_text(json.dumps(frames_record(run), indent=1))
    with open(out / "loops.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=LOOP_COLUMNS)
        w.writeheader()
        w.writerows(accepted_loops(run))
    traj = out / "trajectories"
    for name, r in run.robots.items():
        write_trajectory(traj / f"{name}_est", r.corrected, r.times)
        if name in run.truth:
            write_trajectory(traj / f"{name}_gt", run.truth[name].gt_poses, r.times)
    est_s, _, gt_s = shared_frame_tracks(run)
    for name in est_s:  # the robots in the shared frame (the reference robot's odometry frame)
        write_trajectory(traj / f"{name}_shared_est", est_s[name], run.robots[name].times)
        if name in gt_s:
            write_trajectory(traj / f"{name}_shared_gt", gt_s[name], run.robots[name].times)
    if maps:
        try:
            write_map_exports(out, run)
        except Exception as e:  # noqa: BLE001 (the trajectories and the rest are written; the summary says so)
            log.error("map exports failed (%s: %s); the rest of the results are written", type(e).__name__, e)
            run.info.setdefault("failures", []).append(f"map exports: {type(e).__name__}: {e}")


def write_reports(out: Path, run: Run, summary: dict, title: str, plots: bool = True) -> None:
    """Plots and ``summary.md`` from the evaluated ``summary``."""
    if plots:
        tracks = {}
        for name, r in run.robots.items():
            gt = run.truth[name].gt_poses if name in run.truth else None
            aligned = (r.corrected if gt is None
                       else np.array(summary["robots"][name]["T_gt_est"])[None] @ r.corrected)
            tracks[name] = (aligned, gt)
        plot_trajectories(out / "plots" / "trajectories.png", tracks, f"{title}: each robot's frame")
        est_s, _, gt_s = shared_frame_tracks(run)
        if est_s:
            plot_shared(out / "plots" / "shared_frame.png", est_s, gt_s,
                        f"{title}: shared frame of {run.reference}")
        if "backend_step_ms" in summary["timing"]:
            plot_step_times(out / "plots" / "backend_step_ms.png", summary["timing"]["backend_step_ms"],
                            f"{title}: back-end step time")
        if summary.get("map"):
            plot_map_growth(out / "plots" / "map_growth.png", summary["map"], f"{title}: map size")
    (out / "summary.md").write_text(f"# {title}\n\n{robots_table(summary)}\n\n{team_table(summary)}\n\n"
                                    f"{bandwidth_table(summary)}\n")
