"""Readers and writers of the KITTI odometry file layout, with validation.

- ``velodyne/NNNNNN.bin``: float32 x, y, z, reflectance per point (16 bytes a point), LiDAR frame.
- ``labels/NNNNNN.label``: uint32 per point (SemanticKITTI style); dslam writes its ``PointLabel``.
- ``poses.txt``: one 3x4 row-major camera-0 pose per line (12 numbers), world = first camera frame.
- ``times.txt``: one timestamp (s) per line.
- ``calib.txt``: ``KEY: v1 v2 ...`` lines; ``Tr`` (3x4) maps LiDAR to camera-0 coordinates.

LiDAR poses are ``T_w_lidar = inv(Tr) @ P @ Tr``. Every reader raises :class:`DataError` naming the file
and the problem; point readers drop non-finite points with a logged warning and a count.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from dslam.core.errors import DataError
from dslam.core.geometry import inv
from dslam.io.trajectory_files import read_kitti

log = logging.getLogger(__name__)

POINT_BYTES = 16


def read_bin(path: str | Path) -> np.ndarray:
    """Points (N, 3) float64 of a KITTI velodyne ``.bin``; NaN/inf points are dropped with a warning."""
    return drop_non_finite(read_bin_raw(path), str(path))


def read_bin_raw(path: str | Path) -> np.ndarray:
    """Points (N, 3) float64 of a KITTI velodyne ``.bin`` as stored (NaN/inf kept); checks the size."""
    path = Path(path)
    try:
        size = os.path.getsize(path)
    except OSError as e:
        raise DataError(f"cannot read scan {path}: {e.strerror}") from e
    if size % POINT_BYTES:
        raise DataError(
            f"scan {path} is truncated or not a KITTI .bin: {size} bytes is not a multiple of "
            f"{POINT_BYTES} (x, y, z, intensity as float32)"
        )
    return np.fromfile(path, dtype=np.float32).reshape(-1, 4)[:, :3].astype(np.float64)


def drop_non_finite(points: np.ndarray, source: str) -> np.ndarray:
    """Remove rows with NaN or infinite coordinates, logging how many were dropped from ``source``."""
    finite = np.isfinite(points).all(axis=1)
    bad = int((~finite).sum())
    if bad:
        log.warning("%s: dropped %d of %d points with NaN or infinite coordinates", source, bad, len(points))
        points = points[finite]
    return points


def write_bin(path: str | Path, points: np.ndarray, intensity: np.ndarray | None = None) -> None:
    data = np.zeros((len(points), 4), np.float32)
    data[:, :3] = points
    if intensity is not None:
        data[:, 3] = intensity
    data.tofile(path)


def read_label(path: str | Path, expected: int) -> np.ndarray:
    raw = np.fromfile(path, dtype=np.uint32)
    if len(raw) != expected:
        raise DataError(f"label file {path} has {len(raw)} labels for a scan of {expected} points")
    return raw


def write_label(path: str | Path, labels: np.ndarray) -> None:
    np.asarray(labels, np.uint32).tofile(path)


def _read_rows(path: Path, what: str) -> list[str]:
    try:
        return [ln for ln in path.read_text().splitlines() if ln.strip()]
    except OSError as e:
        raise DataError(f"cannot read {what} file {path}: {e.strerror}") from e
    except UnicodeDecodeError as e:
        raise DataError(f"{what} file {path} is not text") from e


def read_calib(path: str | Path) -> dict[str, np.ndarray]:
    """All ``KEY: numbers`` entries of a calib file; ``Tr`` is required and returned as a 4x4."""
    path = Path(path)
    calib: dict[str, np.ndarray] = {}
    for n, line in enumerate(_read_rows(path, "calib"), 1):
        key, sep, rest = line.partition(":")
        if not sep:
            raise DataError(f"calib file {path} line {n}: expected 'KEY: numbers', got {line[:40]!r}")
        try:
            calib[key.strip()] = np.array([float(v) for v in rest.split()])
        except ValueError as e:
            raise DataError(f"calib file {path} line {n} ({key.strip()}): {e}") from e
    if "Tr" not in calib:
        raise DataError(f"calib file {path} has no 'Tr' (velodyne to camera) entry")
    if calib["Tr"].size != 12:
        raise DataError(f"calib file {path}: 'Tr' has {calib['Tr'].size} numbers, expected 12")
    Tr = np.eye(4)
    Tr[:3, :4] = calib["Tr"].reshape(3, 4)
    calib["Tr"] = Tr
    return calib


def read_poses(path: str | Path) -> np.ndarray:
    """Poses (N, 4, 4) of a KITTI poses file (12 numbers a line), each rotation made orthonormal
    (:func:`dslam.io.trajectory_files.read_kitti`)."""
    return read_kitti(path)


def write_poses(path: str | Path, poses: np.ndarray) -> None:
    np.savetxt(path, np.asarray(poses)[:, :3, :4].reshape(-1, 12), fmt="%.9e")


def read_times(path: str | Path, expected: int | None = None) -> np.ndarray:
    path = Path(path)
    try:
        t = np.array([float(v) for v in _read_rows(path, "times")])
    except ValueError as e:
        raise DataError(f"times file {path}: {e}") from e
    if expected is not None and len(t) != expected:
        raise DataError(f"times file {path} has {len(t)} entries for {expected} frames")
    if len(t) and (not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0)):
        raise DataError(f"times file {path} is not a non-decreasing series of finite numbers")
    return t


def write_times(path: str | Path, times: np.ndarray) -> None:
    np.savetxt(path, np.asarray(times), fmt="%.6e")


def camera_to_lidar(P_cam: np.ndarray, Tr: np.ndarray) -> np.ndarray:
    """KITTI camera-0 poses (N, 4, 4) to LiDAR poses ``inv(Tr) @ P @ Tr`` (world = first LiDAR frame)."""
    return inv(Tr) @ P_cam @ Tr


def lidar_to_camera(T_lidar: np.ndarray, Tr: np.ndarray) -> np.ndarray:
    return Tr @ T_lidar @ inv(Tr)
