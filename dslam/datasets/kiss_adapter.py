"""Adapter that exposes any of kiss-icp's dataloaders (rosbag, mcap, ouster, generic folders, nclt,
mulran, ...) through dslam's :class:`Dataset` interface.

kiss-icp's loaders return ``(points, timestamps)`` per index and, for some, ``gt_poses``. They carry no
common clock, so frame times come from ``rate_hz`` unless the loader exposes ``timestamps``; bags and MCAP
files give their messages' times, and are read by index through :mod:`dslam.datasets.bags`.
"""

from __future__ import annotations

import logging
import weakref
from pathlib import Path

import numpy as np

from dslam.core.errors import DataError
from dslam.core.frame import Frame
from dslam.datasets import bags
from dslam.datasets.base import Dataset, sanitize_points

log = logging.getLogger(__name__)


def kiss_loader_names() -> list[str]:
    from kiss_icp.datasets import available_dataloaders

    return sorted(available_dataloaders())


class KissIcpDataset(Dataset):
    name = "kiss_icp"

    def __init__(self, loader: str, path: str | Path, rate_hz: float = 10.0, **kwargs):
        from kiss_icp.datasets import dataset_factory

        if loader not in kiss_loader_names():
            raise DataError(f"unknown kiss-icp dataloader {loader!r}; "
                            f"available: {', '.join(kiss_loader_names())}")
        bag = loader in bags.BAG_LOADERS
        if bag:
            kwargs["topic"] = bags.preflight(loader, path, kwargs.get("topic"))
        try:
            self._inner = dataset_factory(dataloader=loader, data_dir=Path(path), **kwargs)
        except (OSError, ValueError, KeyError, IndexError, AssertionError) as e:
            raise DataError(f"kiss-icp {loader} loader could not open {path}: {e}") from e
        except SystemExit as e:  # kiss-icp's loaders exit on what they cannot read
            raise DataError(f"kiss-icp {loader} loader could not open {path} (it exited: {e.code})") from e
        self.name = f"kiss_icp:{loader}"
        n = len(self._inner)
        stamps = bags.message_times(self._inner, loader) if bag else getattr(self._inner, "timestamps", None)
        self._times = (np.asarray(stamps, float) if stamps is not None and len(stamps) == n
                       else np.arange(n) / rate_hz)
        self._read = self._inner
        if bag:
            self._read = bags.ForwardCursor(self._inner, f"{self.name} {path}")
            weakref.finalize(self, self._read.close)  # before the loader closes its bag
        gt = getattr(self._inner, "gt_poses", None)
        self._gt = np.asarray(gt) if gt is not None and len(gt) == n else None

    def frame(self, i: int) -> Frame:
        i = self.check_index(i)
        item = self._read[i]
        points, stamps = item if isinstance(item, tuple) else (item, np.zeros(0))
        points = np.asarray(points)
        stamps = np.asarray(stamps, float).ravel()
        if len(stamps) == len(points):
            stamps = stamps[np.isfinite(points[:, :3]).all(1)] if points.ndim == 2 else stamps
        else:
            stamps = np.zeros(0)
        return Frame(index=i, t=float(self._times[i]), points=sanitize_points(points, f"{self.name}[{i}]"),
                     timestamps=stamps)
