"""A KITTI odometry sequence on disk.

Accepts either the official layout (``ROOT/sequences/NN/{velodyne,calib.txt,times.txt}`` with
``ROOT/poses/NN.txt``) or a single sequence folder as ``dslam sim export`` writes it
(``DIR/{velodyne,labels,calib.txt,times.txt,poses.txt}``). Poses are converted to the LiDAR frame.

Scans of the official layout get the same vertical-angle correction of the KITTI velodyne data that
kiss-icp's own KITTI loader applies (``correct_scan``), so figures compare with published ones; single
sequence folders (such as simulated exports) are read as they are unless asked.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path

import numpy as np

from dslam.core.errors import DataError
from dslam.core.frame import Frame
from dslam.datasets import kitti_format as kf
from dslam.datasets.base import Dataset, sanitize_points

log = logging.getLogger(__name__)


def correct_kitti_scan(points: np.ndarray, angle_deg: float = 0.205) -> np.ndarray:
    """KITTI's vertical-angle correction, as kiss-icp applies it (``correct_kitti_scan``): every point
    rotated by ``angle_deg`` about the horizontal axis perpendicular to its azimuth, which raises its
    elevation by that angle and keeps its range and azimuth (the released scans lie that much too low).
    The same rotation in closed form, vectorised (tested equal to kiss-icp's)."""
    th = np.deg2rad(angle_deg)
    x, y, z = np.asarray(points, np.float64).T
    rho = np.sqrt(x * x + y * y)
    scale = np.cos(th) - z * np.sin(th) / np.maximum(rho, 1e-12)  # on the z axis x = y = 0 stay 0
    out = points * scale[:, None]
    out[:, 2] = z * np.cos(th) + rho * np.sin(th)
    return out


def correct_kitti_frame(f: Frame) -> Frame:
    """``f`` with :func:`correct_kitti_scan` applied to its points (labels and times unchanged)."""
    return replace(f, points=correct_kitti_scan(f.points)) if len(f.points) else f


def _sequence_dir(root: Path, sequence: str | None) -> tuple[Path, Path | None]:
    """(sequence folder, poses file or None)."""
    if (root / "velodyne").is_dir():
        poses = root / "poses.txt"
        return root, poses if poses.exists() else None
    if sequence is None:
        raise DataError(f"{root} has no velodyne/ folder; name a sequence for the official KITTI layout")
    seq = str(sequence).zfill(2)
    seq_dir = root / "sequences" / seq
    if not (seq_dir / "velodyne").is_dir():
        raise DataError(f"no KITTI sequence at {seq_dir} (expected a velodyne/ folder there)")
    for poses in (root / "poses" / f"{seq}.txt", seq_dir / "poses.txt"):
        if poses.exists():
            return seq_dir, poses
    return seq_dir, None


class KittiDataset(Dataset):
    name = "kitti"

    def __init__(self, root: str | Path, sequence: str | None = None, correct_scan: bool | None = None):
        self.dir, poses_file = _sequence_dir(Path(root), sequence)
        official = self.dir.parent.name == "sequences"
        self.correct_scan = official if correct_scan is None else correct_scan
        self.scans = sorted((self.dir / "velodyne").glob("*.bin"))
        if not self.scans:
            raise DataError(f"{self.dir / 'velodyne'} holds no .bin scans")
        self.Tr = kf.read_calib(self.dir / "calib.txt")["Tr"]
        times_file = self.dir / "times.txt"
        if times_file.exists():
            self._times = kf.read_times(times_file, expected=len(self.scans))
        else:
            log.warning("%s: no times.txt, assuming 10 Hz", self.dir)
            self._times = np.arange(len(self.scans)) / 10.0
        if poses_file is not None:
            P = kf.read_poses(poses_file)
            if len(P) != len(self.scans):
                raise DataError(f"poses file {poses_file} has {len(P)} poses for {len(self.scans)} scans")
            self._gt = kf.camera_to_lidar(P, self.Tr)
        self.labels_dir = self.dir / "labels"

    def frame(self, i: int) -> Frame:
        f = self.recorded(i)
        return correct_kitti_frame(f) if self.correct_scan else f

    def recorded(self, i: int) -> Frame:
        """Scan ``i`` as stored in its .bin, without the vertical-angle correction."""
        i = self.check_index(i)
        path = self.scans[i]
        xyz = kf.read_bin_raw(path)
        labels = None
        label_file = self.labels_dir / (path.stem + ".label")
        if label_file.exists():
            labels = (kf.read_label(label_file, len(xyz)) & 0xFFFF).astype(np.uint8)[np.isfinite(xyz).all(1)]
        points = sanitize_points(xyz, str(path))
        return Frame(index=i, t=float(self._times[i]), points=points, timestamps=np.zeros(0), labels=labels)
