"""Per-robot views of one sequence, as in the multi-agent dataset converter of Filatov and Krinkin.

Each robot gets a frame range of the base sequence; its clock starts at zero (so all robots run at once),
its ground truth is expressed in its own starting frame (so no robot knows another's initial pose), and
its range may be played backwards (the forward/backward split test).

Frames: the base dataset's world frame ``world``; robot i's frame ``odom_ri`` is its first pose.
``T_world_start`` (for evaluation only, never given to a robot) maps ``odom_ri`` to ``world``.
Robots may play different sequences (Filatov and Krinkin's Table I): different sequences are different
places, so the k-th distinct sequence's frame is put ``k * PLACES_APART_M`` east of the first one's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dslam.core.errors import ConfigError
from dslam.core.frame import Frame
from dslam.core.geometry import inv
from dslam.datasets.base import Dataset
from dslam.datasets.gnss_receiver import GnssConfig, GnssReceiver

PLACES_APART_M = 100_000.0


@dataclass(frozen=True)
class RobotRange:
    name: str
    start: int  # first base frame (inclusive)
    stop: int  # last base frame (exclusive)
    reverse: bool = False


class RobotView(Dataset):
    """Frames ``[start, stop)`` of ``base`` (reversed if asked), re-timed and re-framed for one robot.

    ``gt_poses`` are ``T_start_lidar``, in the robot's own starting frame. With a ``receiver`` each frame
    carries a simulated GNSS fix of its true position (the base ``world`` frame taken as ENU).
    """

    def __init__(self, base: Dataset, spec: RobotRange, receiver: GnssReceiver | None = None,
                 T_world_base: np.ndarray | None = None):
        n = len(base)
        if not (0 <= spec.start < spec.stop <= n):
            raise ConfigError(
                f"robot {spec.name}: frame range [{spec.start}, {spec.stop}) is outside the sequence "
                f"[0, {n}) of {base.name}"
            )
        self.base, self.spec, self.receiver = base, spec, receiver
        if receiver is not None and base.gt_poses is None:
            raise ConfigError(f"gnss.simulate: {base.name} has no ground truth to simulate GNSS fixes from")
        self.name = f"{base.name}/{spec.name}"
        idx = np.arange(spec.start, spec.stop)
        self.base_index = idx[::-1] if spec.reverse else idx
        t = base.times[self.base_index]
        self._times = (t[0] - t) if spec.reverse else (t - t[0])
        gt = base.gt_poses
        if gt is not None:
            start = gt[self.base_index[0]]
            self._gt = inv(start)[None] @ gt[self.base_index]
            self.T_world_start = (np.eye(4) if T_world_base is None else T_world_base) @ start
        else:
            self.T_world_start, self._gt = None, None

    @property
    def gt_world(self) -> np.ndarray | None:
        """Ground truth ``T_world_lidar`` in the evaluation world: the base sequence's frame, moved away for a
        robot on a sequence other than the first one (evaluation only)."""
        return None if self._gt is None else self.T_world_start[None] @ self._gt

    def frame(self, i: int) -> Frame:
        return self._view(i, self.base.frame)

    def recorded(self, i: int) -> Frame:
        return self._view(i, self.base.recorded)

    def _view(self, i: int, read) -> Frame:
        """Frame ``i`` of this robot: the base's frame (``read``) on the robot's clock."""
        i = self.check_index(i)
        f = read(int(self.base_index[i]))
        stamps = f.timestamps
        if self.spec.reverse and len(stamps):  # time runs backwards through the sweep as well
            stamps = stamps.max() + stamps.min() - stamps
        fix = None if self.receiver is None else self.receiver.fix(self.T_world_start @ self._gt[i], i)
        return Frame(index=i, t=float(self._times[i]), points=f.points, timestamps=stamps, labels=f.labels,
                     gnss=fix)


def split(base: Dataset, ranges: list[RobotRange], gnss: GnssConfig | None = None,
          own: dict[str, Dataset] | None = None) -> list[RobotView]:
    """One view per robot, of ``base`` or of the robot's ``own`` dataset; with ``gnss.simulate`` each robot
    gets its own simulated receiver."""
    names = [r.name for r in ranges]
    if len(set(names)) != len(names):
        raise ConfigError(f"robot names must be unique, got {names}")
    simulate = gnss is not None and gnss.simulate
    places: list[int] = [id(base)]  # distinct datasets, in order of first use
    views = []
    for k, r in enumerate(ranges):
        ds = (own or {}).get(r.name, base)
        if id(ds) not in places:
            places.append(id(ds))
        T_world_base = np.eye(4)
        T_world_base[0, 3] = places.index(id(ds)) * PLACES_APART_M
        views.append(RobotView(ds, r, GnssReceiver(gnss, k) if simulate else None, T_world_base))
    return views
