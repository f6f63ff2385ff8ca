"""One robot's mapping: its motion filter, global point map and global height map, kept in the shared
frame with the back end's current poses.

Own keyframes enter when the motion filter has decided them (a second or so after they are taken), with
their dynamic points flagged; peers' 2.5D submaps enter when they arrive, late ones included, as height
grids and (optionally) as cell columns. :meth:`RobotMap.refresh` moves every anchor to the robot's current
estimate and applies the multi-robot rule; it is what a planner would call before reading the map.
"""

from __future__ import annotations

import logging

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dslam.grids.ground import GroundParams, ground_heights
from dslam.grids.heightgrid import HeightGrid
from dslam.mapping.dynamic import MotionFilter, MotionFilterParams
from dslam.mapping.global_map import GlobalMap, GlobalMapParams
from dslam.mapping.height_map import GlobalHeightMap, HeightRaster, cleared_by_others

log = logging.getLogger(__name__)

MOTION, CROSS_ROBOT = "motion", "cross_robot"


class MapConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    enabled: bool = True
    points: GlobalMapParams = GlobalMapParams()
    motion_filter: MotionFilterParams = MotionFilterParams()
    ground: GroundParams = GroundParams()
    cross_robot: bool = Field(True, description="eq. 5: clear points where another robot saw free space")
    # Eq. 5 clears points between these heights above the local ground (``ground``). Over the lowest
    # return in the window, kerbs, verges and slopes put ground points up to half a metre "above" it (the
    # static points eq. 5 then wrongly cleared sat at 0.31-0.52 m); over flat cells 0.4 or 0.3 m would do,
    # but buys little (docs/map.md).
    clear_above_m: float = Field(0.6, ge=0)
    clear_below_m: float = Field(2.5, gt=0)
    height_cell_m: float = Field(1.0, gt=0)
    # Eq. 5 never trusts a peer's free cell within this many steps (4-neighbour) of an obstacle in that
    # peer's own grid: a wall's cell is half seen, and the peer's grid lands in this robot's shared frame
    # only as well as the two robots' poses are known relative to each other (a metre or so on the demo,
    # docs/map.md).
    free_margin_cells: int = Field(2, ge=0)
    free_seen_through: bool = Field(True, description="eq. 5 trusts a peer's empty cell only where the "
                                    "peer saw the next cell outward too (a sign its rays went on past it)")
    sensor_height_m: float = Field(1.73, gt=0,
                                   description="ground below a peer keyframe's origin, for columns")


def grid_columns(grid: HeightGrid, step_m: float, sensor_height_m: float,
                 min_height_m: float = 0.3) -> np.ndarray:
    """Points of a received 2.5D grid (keyframe frame): one column per obstacle cell, from the assumed
    ground (``sensor_height_m`` below the origin) up to the cell's height, every ``step_m``."""
    h = np.nan_to_num(grid.heights, nan=0.0)
    mask = h >= min_height_m
    centres, tops = grid.centres()[mask], h[mask]
    levels = np.arange(step_m, max(float(tops.max(initial=0.0)), step_m) + 1e-9, step_m)
    cols = [np.c_[centres[tops >= z], np.full((tops >= z).sum(), z - sensor_height_m)] for z in levels]
    cols.append(np.c_[centres, tops - sensor_height_m])
    return np.vstack(cols)


class RobotMap:
    def __init__(self, name: str, cfg: MapConfig):
        self.name, self.cfg = name, cfg
        self.motion = MotionFilter(cfg.motion_filter)
        self.points = GlobalMap(cfg.points)
        self.heights = GlobalHeightMap(cfg.height_cell_m, wall_margin_cells=cfg.free_margin_cells,
                                       seen_through=cfg.free_seen_through)
        self._may_clear: dict[int, np.ndarray] = {}
        self._heights: dict[int, np.ndarray] = {}  # own keyframe points' heights above ground
        self._peer_poses: dict[tuple[str, int], np.ndarray] = {}  # peer keyframe poses, peer odometry frame
        self.raster: HeightRaster | None = None

    # -- inputs --------------------------------------------------------------------------------------
    def on_scan(self, index: int, T_odom_lidar: np.ndarray, points: np.ndarray) -> None:
        if self.cfg.motion_filter.enabled:
            for kf in self.motion.add_scan(index, T_odom_lidar, points):
                self._add_own(kf)

    def on_keyframe(self, kf, grid: HeightGrid, stacked: np.ndarray) -> None:
        """An own keyframe, with its 2.5D grid and the stacked cloud (keyframe frame) it was built from:
        its points' heights over the local ground (:mod:`dslam.grids.ground`) guard both removal rules."""
        self.heights.add((self.name, kf.id), grid)
        h = self._heights[kf.id] = ground_heights(kf.cloud, grid, stacked, self.cfg.ground,
                                                  self.cfg.sensor_height_m)
        if self.cfg.motion_filter.enabled:
            self.motion.add_keyframe(kf, h)
        else:
            self._add_own(kf)

    def on_peer_submap(self, peer: str, kf_id: int, grid: HeightGrid, T_odom_peer: np.ndarray) -> None:
        """A peer's submap, whenever it arrives (after an outage too): it joins both maps."""
        self.heights.add((peer, kf_id), grid)
        self._peer_poses[(peer, kf_id)] = T_odom_peer
        if self.cfg.points.peer_columns:
            self.points.add((peer, kf_id),
                            grid_columns(grid, self.cfg.points.column_step_m, self.cfg.sensor_height_m))

    def _add_own(self, kf) -> None:
        a, kept = self.points.add((self.name, kf.id), kf.cloud, None, kf.labels)
        h = self._heights.pop(kf.id)[kept]
        self._may_clear[kf.id] = (h > self.cfg.clear_above_m) & (h < self.cfg.clear_below_m)
        if kf.dynamic is not None:
            self.points.flag((self.name, kf.id), MOTION, kf.dynamic[kept])

    def finish(self) -> None:
        """End of the data: decide the keyframes still waiting for later scans."""
        for kf in self.motion.finish():
            self._add_own(kf)

    # -- the map in the shared frame -----------------------------------------------------------------
    def follow(self, T_shared_own: np.ndarray | None, own: dict[int, np.ndarray],
               frames: dict[str, np.ndarray]) -> int:
        """Move the anchors to the current estimate (cheap: only those that moved are re-transformed):
        ``T_shared_own`` is this robot's odometry frame in the shared frame (None before any loop with the
        reference: the map stays in the own frame), ``own`` the keyframe poses ``T_odom_kf``,
        ``frames[peer]`` the ``T_own_peer`` frame transforms. Returns the anchors re-transformed."""
        T_so = np.eye(4) if T_shared_own is None else T_shared_own
        poses = {(self.name, k): T_so @ T for k, T in own.items()}
        for (peer, j), P in self._peer_poses.items():
            if frames.get(peer) is not None:
                poses[(peer, j)] = T_so @ frames[peer] @ P
        self.heights.set_poses(poses)
        return self.points.set_poses(poses)

    def refresh(self, T_shared_own: np.ndarray | None, own: dict[int, np.ndarray],
                frames: dict[str, np.ndarray]) -> None:
        """:meth:`follow`, then the height raster and the multi-robot rule (what a reader of the map
        needs)."""
        self.follow(T_shared_own, own, frames)
        self.raster = self.heights.raster()
        if self.cfg.cross_robot and self.raster is not None:
            for (robot, k), a in self.points.placed():
                if robot == self.name and k in self._may_clear:
                    self.points.flag((robot, k), CROSS_ROBOT, cleared_by_others(self.raster, robot, a.world,
                                                                               self._may_clear[k]))


class NullMap:
    """Mapping switched off (``mapping.enabled: false``): every input is ignored."""

    raster = None

    def on_scan(self, *a) -> None: ...
    def on_keyframe(self, *a) -> None: ...
    def on_peer_submap(self, *a) -> None: ...
    def finish(self) -> None: ...
    def follow(self, *a) -> int: return 0
    def refresh(self, *a) -> None: ...


def make_map(name: str, cfg: MapConfig):
    return RobotMap(name, cfg) if cfg.enabled else NullMap()
