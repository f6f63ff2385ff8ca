"""The dataset interface every loader implements.

A dataset is a sequence of LiDAR frames with timestamps, and optionally ground-truth LiDAR poses
``T_world_lidar`` (4x4, metres), per-point labels (:class:`dslam.core.frame.PointLabel`) and, for the
simulator, the world mesh. Frame points are (N, 3) float64 in the LiDAR frame.
"""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod

import numpy as np

from dslam.core.errors import DataError
from dslam.core.frame import Frame

log = logging.getLogger(__name__)


def sanitize_points(points: np.ndarray, source: str) -> np.ndarray:
    """Validate a scan's shape, drop NaN/inf points (logged with a count), warn on an empty scan."""
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[1] < 3:
        raise DataError(f"{source}: expected an (N, 3) point array, got shape {points.shape}")
    points = points[:, :3].astype(np.float64, copy=False)
    finite = np.isfinite(points).all(axis=1)
    if not finite.all():
        log.warning("%s: dropped %d of %d points with NaN or infinite coordinates",
                    source, int((~finite).sum()), len(points))
        points = points[finite]
    if len(points) == 0:
        log.warning("%s: empty scan", source)
    return points


class Dataset(ABC):
    """A sequence of LiDAR frames. Subclasses set ``_times`` and, when they have ground truth, ``_gt``."""

    name: str = "dataset"
    Tr: np.ndarray | None = None  # LiDAR to camera-0 calibration (KITTI ``Tr``), when known
    _times: np.ndarray
    _gt: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self._times)

    @abstractmethod
    def frame(self, i: int) -> Frame:
        """Frame ``i`` (0 <= i < len)."""

    def recorded(self, i: int) -> Frame:
        """Frame ``i`` as the sensor recorded it, before any correction this loader applies to its points
        (such as KITTI's vertical-angle correction). The default: the loader applies none, ``frame(i)``."""
        return self.frame(i)

    @property
    def times(self) -> np.ndarray:
        """(N,) frame timestamps in seconds, non-decreasing."""
        return self._times

    @property
    def gt_poses(self) -> np.ndarray | None:
        """(N, 4, 4) ground-truth ``T_world_lidar``, or None when the dataset has none."""
        return self._gt

    def check_index(self, i: int) -> int:
        if not 0 <= i < len(self):
            raise IndexError(f"{self.name}: frame {i} outside [0, {len(self)})")
        return int(i)

    def __iter__(self):
        for i in range(len(self)):
            yield self.frame(i)
