"""Keyframe selection by travelled distance and rotation.

A keyframe keeps its deskewed scan voxel-downsampled in its own LiDAR frame and its odometry pose
``T_odom_lidar``. Defaults: a new keyframe after 4 m of travel or 20 degrees of rotation since the last.
Four metres keeps a keyframe of a robot that drives the other lane of the same street (3.5 m across)
within 5 m of one of ours, the distance at which a revisit counts as one, while a 2.5D submap of about
100 m changes by only a few percent between keyframes; 20 degrees gives corners a keyframe of their own.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dslam.core.geometry import inv, rotation_angle
from dslam.core.gnss import GnssFix


class KeyframeParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    distance_m: float = Field(4.0, gt=0)
    rotation_deg: float = Field(20.0, gt=0)
    voxel_m: float = Field(0.5, gt=0, description="voxel size of the stored keyframe cloud")


@dataclass
class Keyframe:
    id: int  # 0, 1, 2, ... per robot
    frame_index: int  # index of the frame in the robot's own sequence
    t: float  # seconds, robot clock
    T_odom_lidar: np.ndarray  # 4x4, odometry frame of the robot
    cloud: np.ndarray  # (N, 3) float64 in the keyframe's LiDAR frame, voxel-downsampled
    labels: np.ndarray | None = field(default=None, repr=False)  # per point, when the data has them
    dynamic: np.ndarray | None = field(default=None, repr=False)  # per point, once the motion filter decided
    gnss: GnssFix | None = None  # the GNSS fix of the keyframe's scan, when it had one


def voxel_downsample(points: np.ndarray, voxel_m: float, labels: np.ndarray | None = None):
    """One point per voxel, the centroid of its points, voxels counted from the cloud's minimum corner
    (open3d's ``voxel_down_sample_and_trace`` grid); a voxel's label is its first point's. Voxels in
    order of their index. In numpy: open3d's trace hands every voxel's sources back as Python lists,
    five times slower on a scan (issue 19)."""
    if len(points) == 0:
        return points, labels
    points = np.asarray(points, float)
    # voxel indices per axis, on the coordinates as contiguous rows (the (N, 3) columns' reductions are
    # strided: 3 times slower for a scan), the same numbers
    rows = np.ascontiguousarray(points.T)
    kx, ky, kz = (np.floor((row - row.min()) / voxel_m).astype(np.int64) for row in rows)
    dims = [int(k.max()) + 1 for k in (kx, ky, kz)]
    key = (kx * dims[1] + ky) * dims[2] + kz
    order = _stable_order(key, dims[0] * dims[1] * dims[2])
    ks = key[order]
    first = np.r_[True, ks[1:] != ks[:-1]]
    starts = np.flatnonzero(first)
    counts = np.diff(np.r_[starts, len(ks)])
    # each point's voxel (its rank among the voxels), then the sums a voxel by bincount: a voxel's points
    # added one after another in their input order (half the cost of gathering the points in voxel order
    # and reducing the runs, whose pairwise sums differ from these in the last bit: 7e-15 m at 20 m)
    voxel = np.empty(len(key), np.intp)
    voxel[order] = np.cumsum(first) - 1
    sums = np.stack([np.bincount(voxel, weights=row, minlength=len(starts)) for row in rows], axis=1)
    return sums / counts[:, None], None if labels is None else labels[order[starts]]


def _stable_order(key: np.ndarray, n_keys: int) -> np.ndarray:
    """``np.argsort(key, kind="stable")`` (a voxel's first point is its first in the input), for keys in
    [0, n_keys). Made distinct by the point's index, the keys sort the same way unstably; sorting those
    numbers (not their indices) and taking the index back from each is five times faster than a stable
    argsort for a scan's 120k int64 keys (a stable sort of int64 is a merge sort)."""
    n = len(key)
    if n_keys * n >= 2**62:  # key * n + index would overflow int64
        return np.argsort(key, kind="stable")
    return np.sort(key * n + np.arange(n)) % n


class KeyframeSelector:
    def __init__(self, params: KeyframeParams = KeyframeParams()):
        self.params = params
        self.keyframes: list[Keyframe] = []

    def is_keyframe(self, T_odom_lidar: np.ndarray) -> bool:
        if not self.keyframes:
            return True
        delta = inv(self.keyframes[-1].T_odom_lidar) @ T_odom_lidar
        return bool(
            np.linalg.norm(delta[:3, 3]) >= self.params.distance_m
            or np.rad2deg(rotation_angle(delta[:3, :3])) >= self.params.rotation_deg
        )

    def offer(self, frame_index: int, t: float, T_odom_lidar: np.ndarray, points: np.ndarray,
              labels: np.ndarray | None = None, gnss: GnssFix | None = None) -> Keyframe | None:
        """Make a keyframe of this frame if it moved far enough from the last one; else None."""
        if not self.is_keyframe(T_odom_lidar) or len(points) == 0:
            return None
        cloud, lab = voxel_downsample(points, self.params.voxel_m, labels)
        kf = Keyframe(len(self.keyframes), frame_index, t, T_odom_lidar.copy(), cloud, lab, gnss=gnss)
        self.keyframes.append(kf)
        return kf
