"""Typed results of a run: what each robot produced, and the ground truth kept apart for evaluation.

A robot's result holds everything it computed that evaluation may read, and nothing it did not compute:
its trajectory (odometry and corrected, per frame), its keyframes and their final estimates, the frame
transforms it holds, its counters and stage times, and, when those parts ran, its back end's step times
and inputs, its loop detector's candidates, queries, PCM sets and grids, and its global map's anchors.
Ground truth (:class:`Truth`) comes from the dataset, never from a robot. :mod:`dslam.results.store`
writes both to a results folder and reads them back; :mod:`dslam.eval` reads only these.

Poses are 4x4 ``T_<to>_<from>`` in metres: ``odometry`` and ``corrected`` are ``T_odom_lidar`` in the
robot's odometry frame; ``T_reference_own`` is the robot's odometry frame in the reference robot's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from dslam.backend.events import BackendEvent
from dslam.grids.heightgrid import HeightGrid
from dslam.loops.detector import Candidate, Query, SharedLoop
from dslam.loops.pcm import LoopHypothesis
from dslam.mapping.global_map import Anchor, AnchorKey, GlobalMap, GlobalMapParams
from dslam.mapping.height_map import HeightRaster


class Stage(str, Enum):
    """What a robot's time is spent on (``summary.json`` -> ``robots.<r>.timing.stages_s``)."""

    ODOMETRY = "odometry"  # KISS-ICP
    KEYFRAMES_SUBMAPS = "keyframes_submaps"  # keyframe selection and grids, less the stages inside
    MAPPING = "mapping"
    BACKEND = "backend"
    LOOPS = "loops"
    ENCODE = "encode"
    SCANS = "scans"  # reading or simulating the scan: the dataset's time, kept by the team


@dataclass
class Keyframes:
    """A robot's keyframes: ids (K,), frame indices (K,), times (K,) s, odometry poses (K, 4, 4), and
    whether each scan had a GNSS fix (K,)."""

    ids: np.ndarray
    frame_index: np.ndarray
    t: np.ndarray
    T_odom_lidar: np.ndarray
    has_gnss: np.ndarray

    def __len__(self) -> int:
        return len(self.ids)

    def positions(self) -> dict[int, np.ndarray]:
        return {int(k): T[:3, 3] for k, T in zip(self.ids, self.T_odom_lidar)}


@dataclass
class BackendResult:
    """The back end's step times (ms) with the own keyframes in the graph at each step, and its inputs
    in order (enough to replay the same problem into another back end)."""

    kind: str
    step_ms: list[float]
    step_keyframes: list[int]
    events: list[BackendEvent] = field(default_factory=list)


@dataclass
class LoopsResult:
    """The loop detector's record: every candidate and online query, every hypothesis handed to each
    peer's PCM (with the indices PCM accepts at the end; the loops peers verified for us among them, also
    in ``received``), the keyframe poses it saw (own and peers',
    each in its robot's odometry frame), the grids it described, and its stage times (ms)."""

    candidates: list[Candidate]
    queries: list[Query]
    pcm_loops: dict[str, list[LoopHypothesis]]
    pcm_accepted: dict[str, list[int]]
    own_poses: dict[int, np.ndarray]
    peer_poses: dict[str, dict[int, np.ndarray]]
    own_grids: dict[int, HeightGrid]
    peer_grids: dict[str, dict[int, HeightGrid]]
    timing_ms: dict[str, list[float]]
    received: list[SharedLoop] = field(default_factory=list)  # loops peers verified for us, as taken

    @property
    def peers(self) -> list[str]:
        return list(self.peer_grids)

    def sources(self, own: str) -> list[str]:
        """Whose keyframes the loops of robot ``own`` reach: its own path first, then each peer."""
        return [own, *(p for p in self.peers if p != own)]

    def accepted(self, peer: str) -> list[LoopHypothesis]:
        loops = self.pcm_loops.get(peer, [])
        return [loops[i] for i in self.pcm_accepted.get(peer, [])]


@dataclass
class MapResult:
    """The robot's global map at the end of its run: the anchors (points in their keyframe frame, their
    pose in the map's frame, labels and removal flags by rule), the height raster, and the map's own
    bookkeeping (anchors re-transformed, per-update times in ms, bytes held)."""

    params: GlobalMapParams
    anchors: dict[AnchorKey, Anchor]
    raster: HeightRaster | None
    retransformed: int
    update_ms: list[float]
    memory_bytes: int

    def points(self) -> GlobalMap:
        """A :class:`GlobalMap` over the anchors, to voxel-filter them as the robot's map does."""
        m = GlobalMap(self.params)
        m.anchors = self.anchors
        m.retransformed, m.update_ms = self.retransformed, self.update_ms
        return m


@dataclass
class RobotResult:
    """Everything one robot computed in a run (no ground truth)."""

    name: str
    reference: str
    times: np.ndarray  # (N,) s, robot clock
    odometry: np.ndarray  # (N, 4, 4) T_odom_lidar from KISS-ICP
    corrected: np.ndarray  # (N, 4, 4) T_odom_lidar after the back end
    keyframes: Keyframes
    estimate: dict[int, np.ndarray]  # keyframe id -> T_odom_lidar, final estimate
    T_reference_own: np.ndarray | None
    counters: dict  # frames, keyframes, empty frames, submaps received, rejected messages, loops, ...
    stages_s: dict[str, float]  # exclusive seconds per Stage value
    submap_bytes: dict[str, list[int]]  # encoded size of every submap, per variant
    backend: BackendResult | None = None
    loops: LoopsResult | None = None
    map: MapResult | None = None
    extra: dict = field(default_factory=dict)  # what only some runs have (a networked robot's bus counts)
    stages_cpu_s: dict[str, float] = field(default_factory=dict)  # exclusive CPU seconds per Stage value

    @property
    def in_shared_frame(self) -> bool:
        return self.T_reference_own is not None


@dataclass
class Truth:
    """Ground truth of one robot's frames, from the dataset (evaluation only): ``T_world_start`` is its
    first frame's pose in the evaluation world, ``gt_poses`` (N, 4, 4) its poses in that start frame."""

    T_world_start: np.ndarray
    gt_poses: np.ndarray
    base: str = ""  # name of the sequence it plays (robots on different sequences are different places)

    @property
    def gt_world(self) -> np.ndarray:
        return self.T_world_start[None] @ self.gt_poses

    @classmethod
    def of_view(cls, view) -> Truth | None:
        """A robot view's ground truth (:class:`dslam.datasets.split.RobotView`), None where it has none."""
        if view.gt_poses is None:
            return None
        return cls(np.asarray(view.T_world_start), np.asarray(view.gt_poses), view.base.name)


@dataclass
class Run:
    """A finished run as evaluation sees it: the robots' results, their ground truth where known, the
    messages on the bus, and what the run itself recorded (dataset, step times)."""

    robots: dict[str, RobotResult]
    truth: dict[str, Truth]
    messages: list = field(default_factory=list)  # dslam.comm.bus.Record
    info: dict = field(default_factory=dict)

    @property
    def reference(self) -> str:
        return next(iter(self.robots.values())).reference if self.robots else ""
