"""The sliding window's global pass: the whole graph solved again when a loop reaches a keyframe that left
the window, so that a revisit corrects the past, not only the window.

A loop between a new keyframe and one long marginalised pulls the window (through the old keyframe's
re-entry variable) but cannot move what lies between them: the drift of a lap stays in the trajectory.
The pass keeps a :class:`dslam.backend.global_graph.GlobalGraph` (gtsam ISAM2, nothing marginalised)
beside the window, fed lazily: every back-end input since the last pass (:mod:`dslam.backend.events`) is
replayed into it when a pass runs, and the keyframes outside the window take its estimate. Passes run at
most once every ``every`` keyframes while such loops keep coming (a revisit brings one a keyframe), and a
last one when the robot's data ends, so the cost is at most the global baseline's, paid in bursts.
"""

from __future__ import annotations

import logging

from dslam.backend.events import BackendEvent
from dslam.backend.global_graph import GlobalGraph, GlobalParams, Solver
from dslam.backend.params import GraphParams
from dslam.backend.replay import replay

log = logging.getLogger(__name__)


class GlobalPass:
    """The global graph beside a sliding window, the inputs fed so far, and when the next pass is due."""

    def __init__(self, params: GraphParams, every: int):
        shared = {k: getattr(params, k) for k in GraphParams.model_fields}
        shared["gnss_peer_fixes_kept"] = 0  # as the global baseline: nothing folded
        self.graph = GlobalGraph(GlobalParams(**shared, solver=Solver.ISAM2))
        self.every = every
        self.fed = 0  # inputs replayed so far
        self.due = False  # a loop reached outside the window since the last pass
        self.last_pass_kf = -(1 << 30)
        self.passes = 0

    def ready(self, latest: int, final: bool = False) -> bool:
        """Whether a pass should run now (``final``: the robot's data has ended)."""
        return self.due and (final or latest - self.last_pass_kf >= self.every)

    def run(self, inputs: list[BackendEvent], latest: int) -> dict:
        """Replay the inputs not yet fed and solve; the estimate of every own keyframe."""
        replay(inputs[self.fed:], self.graph)
        self.fed, self.due, self.last_pass_kf = len(inputs), False, latest
        self.passes += 1
        log.debug("global pass %d at keyframe %d", self.passes, latest)
        return self.graph.trajectory()
