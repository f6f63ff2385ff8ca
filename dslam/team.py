"""Steps N robots over their time-aligned frames on one bus (the dataset clock drives everything).

Each robot's clock starts at zero (see :mod:`dslam.datasets.split`), so frames of all robots are merged
by time; before a robot processes a frame, the bus delivers everything due by then.
"""

from __future__ import annotations

import logging
import time

from dslam.comm.bus import Bus
from dslam.comm.inprocess import InProcessBus
from dslam.config.schema import DslamConfig
from dslam.core.progress import NullProgress, Progress
from dslam.datasets.split import RobotView
from dslam.robot import Robot
from dslam.viz.live import NullObserver

log = logging.getLogger(__name__)


class Team:
    def __init__(self, cfg: DslamConfig, views: list[RobotView], bus: Bus | None = None,
                 observer: NullObserver | None = None):
        self.views = views
        self.observer = observer or NullObserver()  # a viewer watching the robots from outside
        self.bus = bus if bus is not None else InProcessBus(cfg.comm.bus)
        self.robots = [Robot(v.spec.name, cfg, self.bus) for v in views]
        self.scan_s = [0.0] * len(views)

    def run(self, progress: Progress = NullProgress()) -> None:
        events = sorted((float(v.times[i]), k, i) for k, v in enumerate(self.views) for i in range(len(v)))
        with progress.task(f"{len(self.robots)} robots", len(events)) as bar:
            for t, k, i in events:
                self.bus.step(t)
                t0 = time.perf_counter()
                frame = self.views[k].frame(i)
                self.scan_s[k] += time.perf_counter() - t0
                self.robots[k].step(frame)
                self.observer.after_step(self.robots, k, t)
                bar.advance()
        flush = getattr(self.bus, "flush", None)
        if flush is not None:
            flush()
        for robot in self.robots:  # one robot failing at its end must not cost the others (or its) outputs
            try:
                robot.finish()
            except Exception as e:  # noqa: BLE001 (reported in summary.json, the run's outputs still written)
                robot.failures.append(f"finish: {type(e).__name__}: {e}")
                log.error("%s: failed at the end of its data (%s: %s); its results are written as they are",
                          robot.name, type(e).__name__, e)
