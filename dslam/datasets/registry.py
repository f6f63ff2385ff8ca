"""Build a :class:`Dataset` from the ``dataset`` section of a config; one builder per loader name."""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

from dslam.core.errors import DataError
from dslam.datasets import kitti_format as kf
from dslam.datasets.base import Dataset
from dslam.datasets.sources import DatasetConfig, DatasetKind, SimSource

log = logging.getLogger(__name__)


def load_trajectory(src: SimSource) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """LiDAR poses (N, 4, 4), times (N,) and the calib ``Tr`` (or None) of a sim source."""
    if src.trajectory == "procedural":
        from dslam.sim.routes import procedural_route

        T, times = procedural_route(src.route)
        return T, times, None
    poses = kf.read_poses(src.trajectory)
    Tr = None
    if src.calib is not None:
        Tr = kf.read_calib(src.calib)["Tr"]
        poses = kf.camera_to_lidar(poses, Tr)
    times = (kf.read_times(src.times, expected=len(poses)) if src.times
             else np.arange(len(poses)) / src.sensor.rate_hz)
    return poses, times, Tr


def _sim(cfg: DatasetConfig) -> Dataset:
    from dslam.datasets.sim import SimDataset

    src = cfg.sim
    T, times, Tr = load_trajectory(src)
    return SimDataset(T, times, src.world, src.traffic, src.sensor, level=src.level,
                      traffic_enabled=src.traffic_enabled, Tr=Tr)


def _kitti(cfg: DatasetConfig) -> Dataset:
    from dslam.datasets.kitti import KittiDataset

    return KittiDataset(cfg.kitti.root, cfg.kitti.sequence)


def _kiss(cfg: DatasetConfig) -> Dataset:
    from dslam.datasets.kiss_adapter import KissIcpDataset

    k = cfg.kiss_icp
    return KissIcpDataset(k.loader, k.path, rate_hz=k.rate_hz, **k.options)


BUILDERS: dict[DatasetKind, Callable[[DatasetConfig], Dataset]] = {
    DatasetKind.SIM: _sim,
    DatasetKind.KITTI: _kitti,
    DatasetKind.KISS_ICP: _kiss,
}


def loader_names() -> list[str]:
    return [k.value for k in BUILDERS]


def build_views(cfg) -> tuple[Dataset, list]:
    """The top-level dataset of a :class:`DslamConfig` and one :class:`RobotView` per robot. A robot with a
    ``dataset`` of its own plays that one (built once per distinct section; equal to the top-level one:
    shared)."""
    from dslam.datasets.split import RobotRange, split

    base = build_dataset(cfg.dataset)
    built, own = {cfg.dataset.model_dump_json(): base}, {}
    for r in cfg.robots:
        if r.dataset is not None:
            key = r.dataset.model_dump_json()
            if key not in built:
                built[key] = build_dataset(r.dataset)
            own[r.name] = built[key]
    ranges = [RobotRange(r.name, r.start, r.stop, r.reverse) for r in cfg.robots]
    return base, split(base, ranges, cfg.gnss, own)


def build_dataset(cfg: DatasetConfig) -> Dataset:
    try:
        ds = BUILDERS[cfg.kind](cfg)
    except DataError:
        raise
    except (OSError, ValueError) as e:
        raise DataError(f"cannot build the {cfg.kind.value} dataset: {e}") from e
    if cfg.gt is not None:  # any loader: ground truth from a file of the user's
        from dslam.io.trajectory_files import read_trajectory

        ds._gt = read_trajectory(cfg.gt).for_frames(ds.times, f"the {cfg.kind.value} dataset {ds.name}")
    return ds
