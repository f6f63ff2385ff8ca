"""Recording a run while it goes (``dslam run ... --rerun FILE.rrd``): a team observer that logs each
robot's new keyframe in the shared frame and each loop as its back end takes it in; the whole run (maps,
submaps, final trajectories: :func:`dslam.viz.rerun_log.log_run`) is added when the results are written.

The observer sees the robots of one process from outside, as a viewer does; the robots themselves still
talk only through the bus. :class:`NullObserver` is the default, watching nothing.
"""

from __future__ import annotations

import numpy as np

from dslam.viz.rerun_log import colour, finish, log_run, read_maps, rerun


class NullObserver:
    """Watches nothing (the team's default)."""

    def after_step(self, robots: list, k: int, t: float) -> None:
        """Robot ``k`` of ``robots`` has processed its frame at time ``t`` (s)."""

    def on_results(self, run, out) -> None:
        """The run's results are written to the folder ``out`` and read back as ``run``."""


class LiveRecorder(NullObserver):
    """Logs into a rerun recording stream ``rec`` (:func:`dslam.viz.rerun_log.recording`)."""

    def __init__(self, rec):
        self.rec, self.rr = rec, rerun()
        self.keyframes: dict[str, int] = {}
        self.loops: dict[str, set] = {}

    def _world(self, robot, kf_id: int) -> np.ndarray | None:
        T = robot.T_reference_own()
        est = robot.backend.estimate.get(kf_id)
        return None if T is None or est is None else T @ robot.shared.T_shared_odom() @ est

    def after_step(self, robots: list, k: int, t: float) -> None:
        robot, rr = robots[k], self.rr
        n = len(robot.keyframes)
        if n == self.keyframes.get(robot.name, 0):
            return
        self.keyframes[robot.name] = n
        self.rec.set_time("time", duration=float(t))
        T = self._world(robot, robot.keyframes[-1].id)
        if T is not None:
            self.rec.log(f"world/{robot.name}/pose", rr.Points3D([T[:3, 3]], colors=[colour(k)], radii=1.0))
        by_name = {r.name: r for r in robots}
        seen = self.loops.setdefault(robot.name, set())
        for peer, i, j in sorted(robot.sync.fed - seen):
            seen.add((peer, i, j))
            a, b = self._world(robot, i), self._world(by_name[peer], j) if peer in by_name else None
            if a is None or b is None:
                continue
            kind = "intra" if peer == robot.name else "inter"
            self.rec.log(f"world/loops/{kind}/{robot.name}_{i}_{peer}_{j}",
                         rr.LineStrips3D([[a[:3, 3], b[:3, 3]]]))

    def on_results(self, run, out) -> None:
        log_run(self.rec, run, read_maps(out))
        finish(self.rec)
