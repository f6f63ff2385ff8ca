"""The run: dataset -> robot split -> the team of robots on a bus -> evo evaluation -> outputs.

``Pipeline.run()`` is a list of steps; each step's wall time lands in ``summary.json``. Outputs in the
results folder: ``config.yaml`` (resolved), ``summary.json``, ``summary.md``, ``trajectories/`` (TUM and
KITTI, estimate and ground truth per robot, in the robot's own frame), ``plots/trajectories.png`` and
``messages.csv`` (every message published: sender, receiver, topic, bytes, times, status).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np

from dslam import __version__
from dslam.config import DslamConfig, write_config
from dslam.datasets.registry import build_views
from dslam.datasets.split import RobotView
from dslam.eval.bandwidth import bandwidth_summary, bandwidth_table, write_message_log
from dslam.eval.joint import joint_ate, shared_frame_tracks
from dslam.eval.loops import evaluate_loops
from dslam.eval.map_summary import map_summary, write_map_exports
from dslam.eval.metrics import evaluate_trajectory
from dslam.eval.place import pcm_outlier_test, pr_data, recall_offline
from dslam.eval.plots import plot_map_growth, plot_shared, plot_step_times, plot_trajectories
from dslam.eval.summary import robots_table, team_table, write_summary
from dslam.eval.trajectory_io import write_trajectory
from dslam.progress import NullProgress, Progress
from dslam.team import Team

log = logging.getLogger(__name__)


def backend_timing(team, kind: str) -> dict:
    """Per-step times of every robot's back end (ms): mean, p99, and the series, one entry per step (a
    keyframe or a loop), with the number of own keyframes in the graph at that step (Figure 4's x axis)."""
    out = {"kind": kind}
    for robot in team.robots:
        ms = robot.backend.step_ms if robot.backend is not None else []
        out[robot.name] = {"mean": float(np.mean(ms)) if ms else None,
                           "p99": float(np.percentile(ms, 99)) if ms else None, "series": [round(v, 3) for v in ms],
                           "keyframes": list(robot.backend.step_keyframes) if robot.backend is not None else []}
    return out


def compute_budget(stages_s: dict, duration_s: float) -> dict:
    """A robot's cost against KISS-ICP alone on the same scans in the same run, and against real time.

    ``stages_s`` holds the seconds of each stage; ``scans`` (reading or simulating the scan) is the
    dataset's cost, not the robot's, and is left out of the compute time."""
    compute = sum(v for k, v in stages_s.items() if k != "scans")
    odometry = stages_s.get("odometry", 0.0)
    return {"compute_s": compute, "odometry_s": odometry, "vs_odometry": compute / max(odometry, 1e-9),
            "data_s": duration_s, "real_time_factor": duration_s / max(compute, 1e-9)}


class Pipeline:
    def __init__(self, cfg: DslamConfig, out_dir: str | Path, progress: Progress = NullProgress()):
        self.cfg, self.out, self.progress = cfg, Path(out_dir), progress
        self.summary: dict = {"dslam_version": __version__, "config": cfg.name, "robots": {}, "timing": {}}
        self.views: list[RobotView] = []
        self.estimates: dict[str, np.ndarray] = {}
        self.odometry: dict[str, np.ndarray] = {}

    def run(self) -> dict:
        steps = [self._prepare_output, self._load_dataset, self._team, self._evaluate,
                 self._write_outputs]
        t0 = time.perf_counter()
        stages = self.summary["timing"].setdefault("steps_s", {})
        for step in steps:
            ts = time.perf_counter()
            step()
            stages[step.__name__.lstrip("_")] = time.perf_counter() - ts
        self.summary["timing"]["wall_s"] = time.perf_counter() - t0
        write_summary(self.out / "summary.json", self.summary)
        return self.summary

    # 1. resolved config into the results folder, before anything can fail
    def _prepare_output(self) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        write_config(self.cfg, self.out / "config.yaml")

    # 2. dataset (the simulator builds its world here) and one view per robot
    def _load_dataset(self) -> None:
        self.dataset, self.views = build_views(self.cfg)
        self.summary["dataset"] = {"kind": self.cfg.dataset.kind.value, "name": self.dataset.name,
                                   "frames": len(self.dataset)}
        if any(v.base is not self.dataset for v in self.views):  # robots on sequences of their own
            self.summary["dataset"]["robots"] = {v.spec.name: v.base.name for v in self.views}
        if getattr(self.dataset, "levelling", None):
            self.summary["dataset"]["levelling"] = self.dataset.levelling
        world = getattr(self.dataset, "world", None)
        if world is not None:
            self.summary["dataset"]["world"] = world.counts

    # 3. the robots, time-aligned on one bus
    def _team(self) -> None:
        self.team = Team(self.cfg, self.views)
        t0 = time.perf_counter()
        self.team.run(self.progress)
        self.summary["timing"]["team_s"] = time.perf_counter() - t0
        for k, robot in enumerate(self.team.robots):
            self.estimates[robot.name] = robot.corrected_poses()
            self.odometry[robot.name] = robot.poses
            stages = dict(robot.stages_s, scans=self.team.scan_s[k])
            entry = robot.summary()
            duration = float(self.views[k].times[-1] - self.views[k].times[0]) if len(self.views[k]) else 0.0
            entry["timing"] = {"wall_s": sum(stages.values()), "stages_s": stages,
                               "odometry_hz": entry["frames"] / max(stages["odometry"], 1e-9),
                               **compute_budget(stages, duration)}
            self.summary["robots"][robot.name] = entry
        self.summary["bandwidth"] = bandwidth_summary(self.team)

    # 4. evo metrics against ground truth, where there is one
    def _evaluate(self) -> None:
        for view in self.views:
            name, gt = view.spec.name, view.gt_poses
            entry = self.summary["robots"][name]
            if gt is None:
                log.warning("%s: dataset has no ground truth; no metrics", name)
                continue
            m = evaluate_trajectory(self.estimates[name], gt, self.cfg.eval.rpe_segments_m)
            entry.update(m.as_dict())
            entry["odometry_ate_rmse_m"] = evaluate_trajectory(self.odometry[name], gt, [1e9]).ate_rmse_m
        if self.cfg.backend.enabled:
            joint = joint_ate(self.team)
            self.summary["joint"] = joint
            for name, v in joint.get("backend", {}).items():
                self.summary["robots"][name]["ate_joint_rmse_m"] = v
                self.summary["robots"][name]["odometry_ate_joint_rmse_m"] = joint["odometry"][name]
            self.summary["timing"]["backend_step_ms"] = backend_timing(self.team, self.cfg.backend.kind.value)
        if self.cfg.mapping.enabled:
            one_world = all(v.base is self.dataset for v in self.views)  # else no one truth to compare with
            self.summary["map"] = map_summary(self.team, getattr(self.dataset, "world", None) if one_world else None)
        if self.cfg.loops.enabled and all(v.gt_poses is not None for v in self.views):
            loops = evaluate_loops(self.team)
            loops["recall_at_1_offline"] = recall_offline(self.team, base=self.cfg.loops)
            loops["pcm_outlier_test"] = pcm_outlier_test(self.team, ratio=0.3)
            if self.cfg.eval.pr_data:
                loops["pr"] = pr_data(self.team, base=self.cfg.loops)
            self.summary["loops"] = loops

    # 5. trajectories, plot, table
    def _write_outputs(self) -> None:
        tracks = {}
        for view in self.views:
            name, est, gt = view.spec.name, self.estimates[view.spec.name], view.gt_poses
            write_trajectory(self.out / "trajectories" / f"{name}_est", est, view.times)
            aligned = est
            if gt is not None:
                write_trajectory(self.out / "trajectories" / f"{name}_gt", gt, view.times)
                aligned = np.array(self.summary["robots"][name]["T_gt_est"])[None] @ est
            tracks[name] = (aligned, gt)
        est_s, _, gt_s = shared_frame_tracks(self.team)
        times = {v.spec.name: v.times for v in self.views}
        for name in est_s:  # both robots in the shared frame (r0's odometry frame), for experiments
            write_trajectory(self.out / "trajectories" / f"{name}_shared_est", est_s[name], times[name])
            write_trajectory(self.out / "trajectories" / f"{name}_shared_gt", gt_s[name], times[name])
        if self.cfg.eval.plot:
            plot_trajectories(self.out / "plots" / "trajectories.png", tracks, f"{self.cfg.name}: each robot's frame")
            if est_s:
                plot_shared(self.out / "plots" / "shared_frame.png", est_s, gt_s,
                            f"{self.cfg.name}: shared frame of {self.team.robots[0].reference}")
            if "backend_step_ms" in self.summary["timing"]:
                plot_step_times(self.out / "plots" / "backend_step_ms.png", self.summary["timing"]["backend_step_ms"],
                                f"{self.cfg.name}: back-end step time")
        (self.out / "summary.md").write_text(
            f"# {self.cfg.name}\n\n{robots_table(self.summary)}\n\n{team_table(self.summary)}\n\n"
            f"{bandwidth_table(self.summary)}\n")
        write_message_log(self.out / "messages.csv", self.team.bus.stats.records)
        if self.cfg.mapping.enabled:
            write_map_exports(self.out, self.team)
            if self.cfg.eval.plot and self.summary.get("map"):
                plot_map_growth(self.out / "plots" / "map_growth.png", self.summary["map"], f"{self.cfg.name}: map size")
