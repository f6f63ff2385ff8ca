"""ROS 1 / ROS 2 bags and MCAP files under kiss-icp's ``rosbag`` and ``mcap`` loaders: what dslam adds
around them.

kiss-icp's bag loaders read forward only (``loader[i]`` returns the next message whatever ``i`` is),
learn their timestamps as they go, and ``sys.exit`` on a missing topic. dslam needs each frame by index
(robots sharing one bag read it interleaved), the frame times up front, and a clear error. So:

- :func:`preflight` checks the packages, the file and the topic before the loader opens it, and names the
  PointCloud2 topics there are (``DataError``: a missing topic, several and none chosen, an empty bag);
- :func:`message_times` reads the topic's timestamps in one pass without decoding a cloud (s);
- :class:`ForwardCursor` serves ``frame(i)`` from the forward-only loader: it skips ahead, and re-opens
  the bag (logged once) when asked for an earlier frame;
- MCAP messages are decoded by :func:`cloud_xyz`: kiss-icp 1.3's PointCloud2 reader finds a field's
  type through attributes that messages decoded by ``mcap-ros2-support`` do not have ("Unknown datatype
  code 7").

The optional extra ``pip install 'dslam[bags]'`` brings ``rosbags`` (with evo anyway), ``mcap`` and
``mcap-ros2-support``.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from dslam.core.errors import DataError

log = logging.getLogger(__name__)

POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
BAG_LOADERS = ("rosbag", "mcap")
_NEEDS = {"rosbag": ("rosbags", "rosbags"), "mcap": ("mcap_ros2", "mcap-ros2-support")}


def _require(loader: str) -> None:
    module, package = _NEEDS[loader]
    try:
        __import__(module)
    except ImportError as e:
        raise DataError(f"the {loader} loader needs {package}: pip install 'dslam[bags]'") from e


def _topics_rosbag(path: Path) -> dict[str, int]:
    from rosbags.highlevel import AnyReader

    paths = sorted(path.glob("*.bag")) if path.is_dir() and list(path.glob("*.bag")) else [path]
    try:
        with AnyReader(paths) as bag:
            return {t: info.msgcount for t, info in bag.topics.items() if info.msgtype == POINTCLOUD2}
    except Exception as e:  # rosbags raises its own types for every kind of damage
        raise DataError(f"cannot read bag {path}: {type(e).__name__}: {e}") from e


def _topics_mcap(path: Path) -> dict[str, int]:
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception as e:
        raise DataError(f"cannot read MCAP file {path}: {type(e).__name__}: {e}") from e
    if summary is None:
        raise DataError(f"MCAP file {path} has no summary (not finished writing?)")
    ids = {s.id for s in summary.schemas.values() if s.name == POINTCLOUD2}
    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    return {c.topic: counts.get(c.id, 0) for c in summary.channels.values() if c.schema_id in ids}


def preflight(loader: str, path: str | Path, topic: str | None) -> str:
    """The PointCloud2 topic kiss-icp's ``loader`` should read from ``path``: ``topic`` if the bag has it,
    else the only one there is; anything else is a :class:`DataError` naming the topics."""
    _require(loader)
    path = Path(path)
    if not path.exists():
        raise DataError(f"{loader}: {path} does not exist")
    if loader == "mcap" and not path.is_file():
        raise DataError(f"mcap: {path} is not a file (the mcap loader reads one .mcap file)")
    topics = _topics_rosbag(path) if loader == "rosbag" else _topics_mcap(path)
    listed = ", ".join(f"{t} ({n} messages)" for t, n in sorted(topics.items())) or "none"
    if topic and topic not in topics:
        raise DataError(f"{path} has no PointCloud2 topic {topic!r}; PointCloud2 topics: {listed}")
    if not topic:
        if not topics:
            raise DataError(f"{path} has no PointCloud2 topic")
        if len(topics) > 1:
            raise DataError(f"{path} has several PointCloud2 topics, choose one "
                            f"(dataset.kiss_icp.options.topic): {listed}")
        topic = next(iter(topics))
    if topics[topic] == 0:
        raise DataError(f"{path}: topic {topic!r} holds no message (an empty bag)")
    return topic


def message_times(inner, loader: str) -> np.ndarray:
    """Timestamps (s) of every message of the topic the kiss-icp loader ``inner`` reads: the bag's record
    times (rosbag) or log times (mcap), read without decoding a cloud."""
    if loader == "rosbag":
        return np.array([t / 1e9 for _, t, _ in inner.bag.messages(connections=inner.connections)])
    from mcap.reader import make_reader

    with open(inner.mcap_file, "rb") as f:
        return np.array([m.log_time / 1e9 for _, _, m in make_reader(f).iter_messages(topics=[inner.topic])])


#: PointField datatype codes to numpy types (sensor_msgs/PointField)
_FIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def cloud_xyz(msg) -> tuple[np.ndarray, np.ndarray]:
    """x, y, z (N, 3) float64 of a PointCloud2 message (any point layout), and no per-point times."""
    fields = {f.name: f for f in msg.fields}
    missing = [n for n in "xyz" if n not in fields]
    if missing:
        raise DataError(f"PointCloud2 without field(s) {', '.join(missing)}")
    order = ">" if msg.is_bigendian else "<"
    dtype = np.dtype({"names": list("xyz"), "offsets": [fields[n].offset for n in "xyz"],
                      "formats": [order + _FIELD_TYPES[fields[n].datatype] for n in "xyz"],
                      "itemsize": msg.point_step})
    n = msg.width * msg.height
    raw = np.frombuffer(bytes(msg.data), dtype, count=n)
    return np.stack([raw[c].astype(np.float64) for c in "xyz"], axis=1), np.zeros(0)


class ForwardCursor:
    """Frame ``i`` of a forward-only kiss-icp loader (``loader[i]`` is its next message)."""

    def __init__(self, inner, name: str):
        self.inner, self.name = inner, name
        self.next = 0  # index of the message ``inner`` returns next
        self.reopened = 0

    def close(self) -> None:
        """Let go of the message iterator (an open one holds the bag's database locked)."""
        msgs = getattr(self.inner, "msgs", None)
        if hasattr(msgs, "close"):
            msgs.close()

    def _skip(self) -> None:
        next(self.inner.msgs)
        self.next += 1

    def __getitem__(self, i: int):
        if i < self.next:  # an earlier frame: read the bag again from its start
            if not self.reopened:
                log.warning("%s: frame %d read after frame %d: the bag is read again from its start (one "
                            "bag per robot avoids this)", self.name, i, self.next - 1)
            self.reopened += 1
            self.close()
            self.inner.reset()
            self.next = 0
        while self.next < i:
            self._skip()
        if hasattr(self.inner, "mcap_file"):  # decoded here (see the module docstring)
            item = cloud_xyz(next(self.inner.msgs).ros_msg)
        else:
            item = self.inner[i]
        self.next += 1
        return item
