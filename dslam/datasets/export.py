"""Write frames of any dataset in the KITTI odometry layout (plus the simulator's world mesh as PLY).

``SEQ/velodyne/NNNNNN.bin``, ``SEQ/labels/NNNNNN.label`` (``PointLabel``s, when known), the poses
file (camera-0 poses relative to the first exported frame, KITTI convention), ``SEQ/times.txt``,
``SEQ/calib.txt`` (``Tr``; identity when the source has none), ``SEQ/world.ply`` (simulator only, in the
frame of the first exported LiDAR pose). Two layouts (:class:`Layout`): ``folder``, one sequence folder
(``SEQ = OUT``, poses in ``OUT/poses.txt``) holding the frames as ``frame()`` gives them, corrected;
``official``, the KITTI download's layout (``SEQ = OUT/sequences/NN``, poses in ``OUT/poses/NN.txt``)
holding them as ``recorded()`` gives them, raw, so the KITTI loader applies its vertical-angle correction
to them as to real KITTI.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from enum import Enum
from pathlib import Path

import numpy as np

from dslam.core.geometry import inv, transform_points
from dslam.datasets import kitti_format as kf
from dslam.datasets.base import Dataset

log = logging.getLogger(__name__)


class Layout(str, Enum):
    FOLDER = "folder"  # OUT/{velodyne,labels,calib.txt,times.txt,poses.txt}, frames corrected (frame())
    OFFICIAL = "official"  # OUT/sequences/NN/... + OUT/poses/NN.txt, frames raw (recorded())


def layout_paths(out: Path, layout: Layout | str, sequence: str) -> tuple[Layout, Path, Path]:
    """(layout, sequence folder, poses file) of an export; a clear ValueError for a bad layout or sequence."""
    try:
        layout = Layout(layout)
    except ValueError:
        choices = ", ".join(m.value for m in Layout)
        raise ValueError(f"layout must be one of {choices}, got {layout!r}") from None
    if layout is Layout.FOLDER:
        return layout, out, out / "poses.txt"
    seq = str(sequence).zfill(2)
    if not seq.isdigit():
        raise ValueError(f"a KITTI sequence is a number such as 08, got {sequence!r}")
    return layout, out / "sequences" / seq, out / "poses" / f"{seq}.txt"


def export_kitti(
    ds: Dataset, out: str | Path, start: int, stop: int, progress: Callable[[int], None] = lambda k: None,
    layout: Layout | str = Layout.FOLDER, sequence: str = "00",
) -> Path:
    """Write frames ``[start, stop)`` of ``ds`` under ``out`` in ``layout``; returns ``out``."""
    out = Path(out)
    if not (0 <= start < stop <= len(ds)):
        raise ValueError(f"frame range [{start}, {stop}) outside [0, {len(ds)})")
    layout, seq_dir, poses_file = layout_paths(out, layout, sequence)
    read = ds.recorded if layout is Layout.OFFICIAL else ds.frame
    if layout is Layout.OFFICIAL and not getattr(ds, "correct_scan", False):
        raise ValueError(f"the official layout holds raw scans with KITTI's vertical-angle error, which the "
                         f"KITTI loader corrects; the {ds.name} scans have none (use dataset.sim.realism: "
                         f"kitti, or the folder layout)")
    (seq_dir / "velodyne").mkdir(parents=True, exist_ok=True)
    Tr = getattr(ds, "Tr", None)
    Tr = np.eye(4) if Tr is None else Tr
    has_labels = False
    for k, i in enumerate(range(start, stop)):
        f = read(i)
        kf.write_bin(seq_dir / "velodyne" / f"{k:06d}.bin", f.points)
        if f.labels is not None:
            (seq_dir / "labels").mkdir(exist_ok=True)
            kf.write_label(seq_dir / "labels" / f"{k:06d}.label", f.labels)
            has_labels = True
        progress(k + 1)
    kf.write_times(seq_dir / "times.txt", ds.times[start:stop] - ds.times[start])
    P0 = "7.070912e+02 0 6.018873e+02 0 0 7.070912e+02 1.831104e+02 0 0 0 1 0"
    tr = " ".join(f"{v:.12e}" for v in Tr[:3, :4].ravel())
    (seq_dir / "calib.txt").write_text(f"P0: {P0}\nP1: {P0}\nP2: {P0}\nP3: {P0}\nTr: {tr}\n")
    gt = ds.gt_poses
    if gt is not None:
        T_rel = inv(gt[start])[None] @ gt[start:stop]
        poses_file.parent.mkdir(parents=True, exist_ok=True)
        kf.write_poses(poses_file, kf.lidar_to_camera(T_rel, Tr))
    world = getattr(ds, "world", None)
    if world is not None and gt is not None:
        import open3d as o3d

        mesh = o3d.geometry.TriangleMesh(
            o3d.utility.Vector3dVector(transform_points(inv(gt[start]), world.vertices.astype(np.float64))),
            o3d.utility.Vector3iVector(world.triangles.astype(np.int32)),
        )
        o3d.io.write_triangle_mesh(str(seq_dir / "world.ply"), mesh)
    log.info("exported frames [%d, %d) to %s (%s layout, labels: %s)", start, stop, seq_dir, layout.value,
             has_labels)
    return out
