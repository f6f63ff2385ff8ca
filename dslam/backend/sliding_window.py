"""Per-robot iSAM2 sliding-window optimisation (eq. 3 of Han et al. 2024) on gtsam's
``IncrementalFixedLagSmoother``, over the last N keyframes (factors and keys: :mod:`dslam.backend.graph`).

Timestamps are keyframe indices, so a lag of N - 1 keeps the last N keyframes. On top of the shared graph:
- the frame transforms ``t_p`` are re-stamped at every step, so they never leave the window;
- every loop gets a fresh peer keyframe ``q_n`` (an older one may have been marginalised);
- ``r_n``: an own keyframe that left the window and is needed by a loop again enters as a fresh variable
  with a prior at its last estimate, so no factor ever touches a marginalised key (gtsam would raise, and
  the smoother is unusable after that).

The marginal factor that iSAM2 leaves on the window's oldest keyframe when older ones are marginalised is
the prior that keeps the window from jumping at its junction with the fixed past (E_f).

With ``global_pass`` (default), a loop that reaches a keyframe outside the window also triggers a solve
of the whole graph (:mod:`dslam.backend.global_pass`), whose estimate the keyframes outside the window
take; the window itself stays the online estimate. A later loop's re-entry prior then holds its old
keyframe at the corrected estimate (the past is taken as fixed, as always; the window's marginal prior
still holds the past it left). When the data ends (:meth:`finish`), a last pass answers for every
keyframe and for the frame transforms. Without ``global_pass``, this is the paper's window alone.

gtsam 4.3's ``IncrementalFixedLagSmoother`` can throw on some combinations of factor removal (a loop PCM
dropped) and marginalisation ("Asking to remove variables from the variable index that are not unused";
borglab/gtsam#1679, #2478, #2479, fixed after 4.3), and the smoother is unusable after. Then the window
falls back on the global graph (:attr:`broken` says why, and the robot's result reports it): every input
so far is replayed into it and every step after is its step, so the robot goes on as the global baseline.
"""

from __future__ import annotations

import logging
import time

import gtsam
from gtsam.symbol_shorthand import R, X
from pydantic import Field

from dslam.backend.global_pass import GlobalPass
from dslam.backend.graph import PoseGraphBackend
from dslam.backend.params import GraphParams, Sigmas, _six, diagonal, isam2_params

log = logging.getLogger(__name__)


class SlidingWindowParams(GraphParams):
    window_keyframes: int = Field(10, ge=2)
    reentry_sigmas: Sigmas = _six([0.005] * 3 + [0.1] * 3)
    # A peer's fixes tie t_p and e, which never leave the window, so they are not marginalised: past 20
    # (about 80 m of the peer's path) the older ones are folded into one linear factor.
    gnss_peer_fixes_kept: int = Field(20, ge=0)
    global_pass: bool = Field(True, description="solve the whole graph when a loop reaches a keyframe "
                              "that left the window; the keyframes outside it take that estimate")
    global_pass_every: int = Field(5, ge=1, description="at most one pass per this many keyframes")


class SlidingWindow(PoseGraphBackend):
    def __init__(self, params: SlidingWindowParams | None = None):
        super().__init__(params or SlidingWindowParams())
        self.REENTRY = diagonal(self.params.reentry_sigmas)
        lag = float(self.params.window_keyframes - 1)
        self.smoother = gtsam.IncrementalFixedLagSmoother(lag, isam2_params(self.params))
        p = self.params
        self.pass_ = GlobalPass(p, p.global_pass_every) if p.global_pass else None
        self.final = False  # the robot's data has ended and a last pass answers for the whole graph
        self.broken: str | None = None  # why the smoother failed, once it has: the global graph answers

    def in_window(self, k: int) -> bool:
        return self.latest - k < self.params.window_keyframes - 1 and k in self.odom

    @property
    def answering(self) -> bool:
        """Whether the global graph answers for everything (the last pass ran, or the smoother broke)."""
        return self.final or self.broken is not None

    # -- the global pass -----------------------------------------------------------------------------
    def add_keyframe(self, k, T_odom_kf, gnss=None) -> None:
        super().add_keyframe(k, T_odom_kf, gnss)
        self._maybe_pass()

    def add_loop(self, peer, i, T_odom_peer_j, T_own_peer, j=None, loop_id=None) -> None:
        outside = not self.in_window(i)
        super().add_loop(peer, i, T_odom_peer_j, T_own_peer, j, loop_id)
        self._reached_outside(outside)

    def add_own_loop(self, i, j, T_i_j, loop_id=None) -> None:
        outside = not (self.in_window(i) and self.in_window(j))
        super().add_own_loop(i, j, T_i_j, loop_id)
        self._reached_outside(outside)

    def finish(self) -> None:
        """A last pass over every input, if any pass ran: then the whole trajectory and the frame
        transforms are the global graph's, consistent with one another."""
        if self.broken is not None:
            self.pass_.run(self.inputs, self.latest)  # inputs that made no step of their own
            self.estimate.update(self.pass_.graph.trajectory())
            return
        if self.pass_ is None or not (self.pass_.due or self.pass_.passes):
            return
        self.pass_.due = True
        self._maybe_pass(final=True)
        self.estimate.update(self.pass_.graph.trajectory())
        self.final = True

    def frame_transform(self, peer: str):
        return self.pass_.graph.frame_transform(peer) if self.answering else super().frame_transform(peer)

    def enu_transform(self):
        return self.pass_.graph.enu_transform() if self.answering else super().enu_transform()

    def _reached_outside(self, outside: bool) -> None:
        if outside and self.pass_ is not None:
            self.pass_.due = True
            self._maybe_pass()

    def _maybe_pass(self, final: bool = False) -> None:
        if self.broken is not None or self.pass_ is None or not self.pass_.ready(self.latest, final):
            return
        t0 = time.perf_counter()
        start = self.latest - self.params.window_keyframes + 1  # the window's keyframes (see _refresh)
        for k, T in self.pass_.run(self.inputs, self.latest).items():
            if k < start:
                self.estimate[k] = T
        self.step_ms.append(1000 * (time.perf_counter() - t0))  # a pass is a step, timed like one
        self.step_keyframes.append(len(self.odom))

    def _own_key(self, i, graph, values, stamps) -> int:
        if self.in_window(i) or self.broken is not None:
            return X(i)
        key = self._fresh(R)  # left the window: re-enter as a fresh variable held at its last estimate
        graph.add(gtsam.PriorFactorPose3(key, gtsam.Pose3(self.estimate[i]), self.REENTRY))
        values.insert(key, gtsam.Pose3(self.estimate[i]))
        stamps[key] = float(self.latest)
        return key

    def _solve(self, graph, values, stamps, remove) -> list[int]:
        if self.broken is None:
            for key in self._frames:  # keep the frame transforms in the window
                stamps[key] = float(self.latest)
            try:
                self.smoother.update(graph, values, stamps, remove)
                return list(self.smoother.getISAM2Result().getNewFactorsIndices())
            except (RuntimeError, ValueError, IndexError) as e:
                self.broken = f"{type(e).__name__}: {e}"
                log.error("sliding window failed at keyframe %d (%s); the global graph goes on in its place",
                          self.latest, self.broken)
                if self.pass_ is None:
                    self.pass_ = GlobalPass(self.params, self.params.global_pass_every)
        self.pass_.run(self.inputs, self.latest)  # every input so far, this one included
        return list(range(graph.size()))  # removal goes through the replayed events, not these indices

    def _values(self) -> gtsam.Values:
        return self.pass_.graph._values() if self.broken is not None else self.smoother.calculateEstimate()

    def _refresh(self, est) -> None:
        if self.broken is not None:
            self.estimate.update(self.pass_.graph.trajectory())
            return
        # only the window moves; keyframes that left it keep the estimate they left with
        for k in range(max(0, self.latest - self.params.window_keyframes + 1), self.latest + 1):
            if est.exists(X(k)):
                self.estimate[k] = est.atPose3(X(k)).matrix()

    def _factors(self) -> gtsam.NonlinearFactorGraph:
        return self.smoother.getFactors()

    def _removable(self, idx) -> bool:
        if self.broken is not None:
            return True
        factors = self.smoother.getFactors()
        return all(i < factors.size() and factors.exists(i) for i in idx)
