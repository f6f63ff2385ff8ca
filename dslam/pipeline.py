"""The run: dataset -> robot split -> the team of robots on a bus -> results folder -> evaluation -> reports.

``Pipeline.run()`` is a list of steps; each step's wall time lands in ``summary.json``. The robots'
results, the ground truth, the bus log, the trajectories and the maps are written to the results folder
before evaluation starts; evaluation then reads the folder (:func:`dslam.results.read_run`), as it does
for a team of robot processes. Every file and key: docs/outputs.md.
"""

from __future__ import annotations

import logging
import shutil
import time
from pathlib import Path

import scipy.fft

from dslam import __version__
from dslam.config import DslamConfig, write_config
from dslam.core.parallel import threads
from dslam.core.progress import NullProgress, Progress
from dslam.datasets.registry import build_views
from dslam.datasets.split import RobotView
from dslam.eval.evaluate import evaluate
from dslam.eval.outputs import write_exports, write_reports
from dslam.eval.summary import write_summary
from dslam.results import Stage, Truth, read_run, write_messages, write_robot, write_run_info, write_truth
from dslam.results.store import ROBOTS, TRUTH
from dslam.team import Team
from dslam.viz.live import NullObserver

log = logging.getLogger(__name__)


class Pipeline:
    def __init__(self, cfg: DslamConfig, out_dir: str | Path, progress: Progress = NullProgress(),
                 observer: NullObserver | None = None):
        self.cfg, self.out, self.progress = cfg, Path(out_dir), progress
        self.observer = observer or NullObserver()  # a viewer recording the run (dslam run --rerun)
        self.summary: dict = {"dslam_version": __version__, "config": cfg.name, "robots": {}, "timing": {}}
        self.views: list[RobotView] = []

    def run(self) -> dict:
        steps = [self._prepare_output, self._load_dataset, self._team, self._write_results, self._evaluate,
                 self._write_reports]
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
        for stale in (ROBOTS, TRUTH):  # an earlier run's robots must not be read as this run's
            shutil.rmtree(self.out / stale, ignore_errors=True)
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
        self.team = Team(self.cfg, self.views, observer=self.observer)
        t0 = time.perf_counter()
        # the robots run one after another: their FFTs and the parts of their steps may use every core
        with scipy.fft.set_workers(-1), threads(-1):
            self.team.run(self.progress)
        self.summary["timing"]["team_s"] = time.perf_counter() - t0

    # 4. the results folder: robots' results, ground truth, the bus log, trajectories and maps
    def _write_results(self) -> None:
        for k, robot in enumerate(self.team.robots):
            result = robot.result()
            result.stages_s[Stage.SCANS.value] = self.team.scan_s[k]  # the dataset's time, not the robot's
            write_robot(self.out, result)
        for view in self.views:
            if (truth := Truth.of_view(view)) is not None:
                write_truth(self.out, view.spec.name, truth)
        write_messages(self.out / "messages.csv", self.team.bus.stats.records)
        write_run_info(self.out, {"robots": [r.name for r in self.team.robots],
                                  "dataset": self.summary["dataset"]})
        self.run_result = read_run(self.out)
        write_exports(self.out, self.run_result, maps=self.cfg.mapping.enabled)
        self.observer.on_results(self.run_result, self.out)
        if failures := self.run_result.info.get("failures"):
            self.summary["failures"] = failures

    # 5. evaluation, from the results folder alone
    def _evaluate(self) -> None:
        one_world = all(v.base is self.dataset for v in self.views)  # else no one truth to compare with
        world = getattr(self.dataset, "world", None) if one_world else None
        evaluated = evaluate(self.run_result, self.cfg, world)
        self.summary["robots"] = evaluated.pop("robots")
        self.summary["timing"].update(evaluated.pop("timing"))
        self.summary.update(evaluated)

    # 6. plots and the tables
    def _write_reports(self) -> None:
        write_reports(self.out, self.run_result, self.summary, self.cfg.name, plots=self.cfg.eval.plot)
