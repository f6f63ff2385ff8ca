"""Back ends on gtsam factor graphs: the per-robot iSAM2 sliding window and the global baseline."""

from dslam.backend.factory import BackendKind, make_backend
from dslam.backend.global_graph import GlobalGraph, GlobalParams, Solver
from dslam.backend.sliding_window import SlidingWindow, SlidingWindowParams

__all__ = ["BackendKind", "GlobalGraph", "GlobalParams", "SlidingWindow", "SlidingWindowParams", "Solver",
           "make_backend"]
