"""The global point map of one robot, in the shared frame, anchored to keyframes.

Every keyframe (own, or a peer's submap) enters as an *anchor*: its points in its own keyframe frame,
never moved, plus the anchor's current pose ``T_shared_kf``. When the back end moves poses,
:meth:`GlobalMap.set_poses` moves only the anchors whose pose changed by more than a tolerance (a
sliding window moves at most its last 10 keyframes and the frames of peers), and :meth:`cloud`
transforms the anchors and voxel-filters them (open3d) at ``voxel_m``: one point per voxel, so the map's
size is bounded by the volume seen, not by the time spent there.

An anchor holds its points as int16 centimetres in the keyframe frame (6 bytes a point, to 5 mm: a
keyframe's points lie within ``max_range_m``, well inside +-327 m), a label byte where the data has
labels and a byte per removal rule; the shared-frame points are computed when asked for, never kept
(issue 19: 8-9 bytes a point, against 26 with float32 points and a cached transformed copy).

Points flagged removed (dynamic, or cleared by another robot's free-space observation) stay in their
anchor with the flag, so the rules can be measured and re-applied, but never reach :meth:`cloud`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import open3d as o3d
from pydantic import BaseModel, ConfigDict, Field

from dslam.core.geometry import transform_points

AnchorKey = tuple[str, int]  # (robot, keyframe id)
CM_LIMIT_M = 327.0  # int16 centimetres hold a point this far from its keyframe


class GlobalMapParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    enabled: bool = True
    voxel_m: float = Field(0.25, gt=0, description="leaf size of the voxel filter")
    max_range_m: float = Field(50.0, gt=0, le=CM_LIMIT_M,
                               description="keyframe points farther than this stay out")
    move_tolerance_m: float = Field(0.01, ge=0, description="re-transform an anchor that moved more")
    move_tolerance_rad: float = Field(0.001, ge=0)
    peer_columns: bool = Field(True, description="peers' 2.5D submaps enter as cell columns")
    column_step_m: float = Field(0.5, gt=0)


@dataclass
class Anchor:
    cm: np.ndarray  # (N, 3) int16, the points in the keyframe frame, centimetres
    T_shared_kf: np.ndarray | None = None  # None until the anchor's place in the shared frame is known
    labels: np.ndarray | None = None  # (N,) uint8, where the data has labels
    reasons: dict[str, np.ndarray] = field(default_factory=dict)  # rule name -> (N,) bool: removed by it

    @classmethod
    def of_points(cls, points: np.ndarray, labels: np.ndarray | None = None) -> Anchor:
        """An anchor of points (N, 3) in metres, keyframe frame (within ``CM_LIMIT_M``)."""
        cm = np.rint(np.clip(np.asarray(points, float), -CM_LIMIT_M, CM_LIMIT_M) * 100).astype(np.int16)
        return cls(cm.reshape(-1, 3), None, None if labels is None else np.asarray(labels, np.uint8))

    @property
    def points(self) -> np.ndarray:
        """(N, 3) float32, keyframe frame, metres."""
        return self.cm.astype(np.float32) * np.float32(0.01)

    @property
    def removed(self) -> np.ndarray:
        """(N,) bool: removed by any rule."""
        if not self.reasons:
            return np.zeros(len(self.cm), bool)
        return np.logical_or.reduce(list(self.reasons.values()))

    @property
    def world(self) -> np.ndarray | None:
        """(N, 3) float32, the points in the shared frame (None before the anchor is placed)."""
        if self.T_shared_kf is None:
            return None
        return transform_points(self.T_shared_kf, self.points).astype(np.float32)

    def place(self, T_shared_kf: np.ndarray) -> None:
        """Put the anchor at ``T_shared_kf``."""
        self.T_shared_kf = np.array(T_shared_kf, float)


class GlobalMap:
    def __init__(self, params: GlobalMapParams = GlobalMapParams()):
        self.p = params
        self.anchors: dict[AnchorKey, Anchor] = {}
        self.retransformed = 0  # anchors re-transformed over the map's life
        self.update_ms: list[float] = []

    def add(self, key: AnchorKey, points: np.ndarray, T_shared_kf: np.ndarray | None = None,
            labels: np.ndarray | None = None) -> tuple[Anchor, np.ndarray]:
        """A keyframe's points (keyframe frame, metres), within ``max_range_m`` of its origin; returns the
        anchor and which of the points given it holds (``kept``, (M,) bool)."""
        keep = np.linalg.norm(points, axis=1) <= self.p.max_range_m
        a = Anchor.of_points(points[keep], None if labels is None else labels[keep])
        self.anchors[key] = a
        if T_shared_kf is not None:
            self._place(a, T_shared_kf)
        return a, keep

    def flag(self, key: AnchorKey, rule: str, mask: np.ndarray) -> None:
        """Mark an anchor's points removed by ``rule`` (mask over the points as added, range-cut)."""
        self.anchors[key].reasons[rule] = np.asarray(mask, bool)

    def _place(self, a: Anchor, T: np.ndarray) -> None:
        a.place(T)
        self.retransformed += 1

    def set_poses(self, poses: dict[AnchorKey, np.ndarray]) -> int:
        """Move anchors to new poses; returns how many were re-transformed. The move of every placed
        anchor is tested in one batch (its rigid relative transform, by translation and angle)."""
        t0 = time.perf_counter()
        todo = [(a, T) for key, T in poses.items()
                if (a := self.anchors.get(key)) is not None and T is not None]
        placed = [k for k, (a, _) in enumerate(todo) if a.T_shared_kf is not None]
        moved = np.ones(len(todo), bool)
        if placed:
            A = np.stack([todo[k][0].T_shared_kf for k in placed])
            B = np.stack([np.asarray(todo[k][1], float) for k in placed])
            # the relative transform inv(A) B: its translation Ra^T (tb - ta) is as long as tb - ta
            cos = (np.einsum("nji,nji->n", A[:, :3, :3], B[:, :3, :3]) - 1.0) / 2.0  # trace of Ra^T Rb
            moved[placed] = ((np.linalg.norm(B[:, :3, 3] - A[:, :3, 3], axis=1) > self.p.move_tolerance_m)
                             | (np.arccos(np.clip(cos, -1.0, 1.0)) > self.p.move_tolerance_rad))
        for (a, T), m in zip(todo, moved):
            if m:
                self._place(a, T)
        self.update_ms.append(1000 * (time.perf_counter() - t0))
        return int(moved.sum())

    def placed(self) -> list[tuple[AnchorKey, Anchor]]:
        return [(k, a) for k, a in self.anchors.items() if a.T_shared_kf is not None]

    def cloud(self, robots: set[str] | None = None, keys: set[AnchorKey] | None = None) -> np.ndarray:
        """(M, 3) voxel-filtered points of the placed anchors (of ``robots`` only, or of ``keys`` only, if
        given), shared frame."""
        parts = [a.world[~a.removed] for k, a in self.placed()
                 if (robots is None or k[0] in robots) and (keys is None or k in keys)]  # world: computed
        if not parts:
            return np.zeros((0, 3))
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.vstack(parts).astype(np.float64)))
        return np.asarray(pc.voxel_down_sample(self.p.voxel_m).points)

    def raw_points(self) -> int:
        return int(sum(len(a.cm) for a in self.anchors.values()))

    def memory_bytes(self) -> int:
        """Bytes held by the anchors (points, labels and removal flags)."""
        return int(sum(a.cm.nbytes + (a.labels.nbytes if a.labels is not None else 0)
                       + sum(m.nbytes for m in a.reasons.values()) for a in self.anchors.values()))
