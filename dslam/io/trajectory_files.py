"""Trajectory files a user brings as ground truth: KITTI (12 numbers a line, one pose per frame) and TUM
(``timestamp x y z qx qy qz qw``, evo's format), told apart by the numbers on their first line.

Poses are ``T_world_lidar`` (4x4, metres) in whatever world frame the file uses; rotations are made
orthonormal on load (:func:`repaired`). A malformed file is a
:class:`DataError` naming the file and the line.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from dslam.core.errors import DataError
from dslam.core.geometry import orthonormalize

log = logging.getLogger(__name__)

#: a pose file's rotations further than this from orthonormal are repaired with a warning (below: silently)
ROTATION_TOLERANCE = 1e-3


@dataclass(frozen=True)
class TrajectoryFile:
    """Poses (N, 4, 4) and, for a TUM file, their timestamps (N,) in seconds."""

    path: Path
    poses: np.ndarray
    times: np.ndarray | None = None

    def for_frames(self, times: np.ndarray, what: str, max_dt_s: float = 0.01) -> np.ndarray:
        """One pose per frame of ``what`` (a robot, a dataset), whose frame times (s) are ``times``: a KITTI
        file must hold exactly that many poses; a TUM file's timestamps are associated to the frames (the
        nearest, within ``max_dt_s``, as ``evo_ape`` associates), and every frame needs one."""
        n = len(times)
        if self.times is None:
            if len(self.poses) != n:
                raise DataError(f"ground truth {self.path} has {len(self.poses)} poses for the {n} frames of "
                                f"{what}")
            return self.poses
        order = np.argsort(self.times)
        t = self.times[order]
        i = np.searchsorted(t, times)
        lo, hi = np.clip(i - 1, 0, len(t) - 1), np.clip(i, 0, len(t) - 1)
        k = np.where(np.abs(t[lo] - times) <= np.abs(t[hi] - times), lo, hi)  # the nearest timestamp
        miss = np.abs(t[k] - times) > max_dt_s
        if miss.any():
            first = int(np.argmax(miss))
            raise DataError(f"ground truth {self.path}: no pose within {max_dt_s * 1000:.0f} ms of "
                            f"{int(miss.sum())} of the {n} frames of {what} (first: frame {first} at "
                            f"{times[first]:.3f} s; the file covers {t[0]:.3f}-{t[-1]:.3f} s)")
        return self.poses[order][k]


def _rows(path: Path) -> list[tuple[int, list[str]]]:
    """(line number, fields) of every line that is not blank or a ``#`` comment."""
    try:
        text = path.read_text()
    except OSError as e:
        raise DataError(f"cannot read trajectory {path}: {e.strerror}") from e
    except UnicodeDecodeError as e:
        raise DataError(f"trajectory {path} is not text") from e
    return [(n, ln.replace(",", " ").split()) for n, ln in enumerate(text.splitlines(), 1)
            if ln.strip() and not ln.lstrip().startswith("#")]


def _numbers(path: Path, n: int, fields: list[str], width: int) -> np.ndarray:
    try:
        vals = np.array([float(v) for v in fields])
    except ValueError as e:
        raise DataError(f"trajectory {path} line {n}: {e}") from e
    if vals.size != width or not np.all(np.isfinite(vals)):
        raise DataError(f"trajectory {path} line {n}: expected {width} finite numbers, got "
                        f"{' '.join(fields)[:60]!r}")
    return vals


def repaired(poses: np.ndarray, path: str | Path) -> np.ndarray:
    """Poses read from ``path`` with their rotations replaced by the nearest orthonormal ones: files that
    give rotations to a few decimals are common, and evo rejects a rotation that is not one. Past
    :data:`ROTATION_TOLERANCE` the repair is logged with the worst line; a degenerate rotation (a zero
    row, a reflection) is an error."""
    P, dev = orthonormalize(poses)
    det = np.linalg.det(poses[:, :3, :3])
    bad = np.flatnonzero(~(det > 0.5))
    if len(bad):
        raise DataError(f"poses file {path} line {bad[0] + 1}: not a rotation "
                        f"(determinant {det[bad[0]]:.3g})")
    worst = int(np.argmax(dev)) if len(dev) else 0
    if len(dev) and dev[worst] > ROTATION_TOLERANCE:
        log.warning("%s: %d rotations are not orthonormal (worst: line %d, off by %.2g); made orthonormal",
                    path, int((dev > ROTATION_TOLERANCE).sum()), worst + 1, dev[worst])
    return P


def read_kitti(path: str | Path) -> np.ndarray:
    """Poses (N, 4, 4) of a KITTI poses file (12 numbers a line, row-major 3x4), rotations repaired."""
    path = Path(path)
    try:
        rows = [ln for ln in path.read_text().splitlines() if ln.strip()]
    except OSError as e:
        raise DataError(f"cannot read poses file {path}: {e.strerror}") from e
    except UnicodeDecodeError as e:
        raise DataError(f"poses file {path} is not text") from e
    if not rows:
        raise DataError(f"poses file {path} is empty")
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    for n, line in enumerate(rows, 1):
        try:
            vals = np.array([float(v) for v in line.split()])
        except ValueError as e:
            raise DataError(f"poses file {path} line {n}: {e}") from e
        if vals.size != 12 or not np.all(np.isfinite(vals)):
            raise DataError(f"poses file {path} line {n}: expected 12 finite numbers, got {vals.size}")
        poses[n - 1, :3, :4] = vals.reshape(3, 4)
    return repaired(poses, path)


def read_trajectory(path: str | Path) -> TrajectoryFile:
    """A KITTI or TUM trajectory file (see the module docstring)."""
    path = Path(path)
    rows = _rows(path)
    if not rows:
        raise DataError(f"trajectory {path} holds no pose")
    width = len(rows[0][1])
    if width == 12:
        return TrajectoryFile(path, read_kitti(path))
    if width != 8:
        raise DataError(f"trajectory {path} line {rows[0][0]}: {width} numbers; a KITTI file has 12 a line, "
                        "a TUM file 8 (timestamp x y z qx qy qz qw)")
    vals = np.array([_numbers(path, n, f, 8) for n, f in rows])
    q = vals[:, 4:8]
    norm = np.linalg.norm(q, axis=1)
    if (norm < 1e-6).any():
        raise DataError(f"trajectory {path} line {rows[int(np.argmax(norm < 1e-6))][0]}: zero quaternion")
    P = np.tile(np.eye(4), (len(vals), 1, 1))
    P[:, :3, :3] = Rotation.from_quat(q / norm[:, None]).as_matrix()  # scipy's order: x, y, z, w as TUM
    P[:, :3, 3] = vals[:, 1:4]
    return TrajectoryFile(path, P, vals[:, 0])
