"""One robot: KISS-ICP odometry, keyframes, a 2.5D submap per keyframe, published through the bus.

A robot knows other robots only through the bytes the bus hands it: it decodes them itself and drops
what does not decode (counted by reason), so a corrupted or hostile message never stops it.
"""

from __future__ import annotations

import logging
import time
from collections import Counter, defaultdict

import numpy as np

from dslam.backend import make_backend
from dslam.comm.bus import Bus
from dslam.comm.codec import DecodeError, decode, encode
from dslam.comm.messages import TOPIC, Header, Message, Submap2D, Submap25D, heights_from_occupancy
from dslam.config.schema import DslamConfig, PoseSource
from dslam.datasets.base import Frame
from dslam.frontend.keyframes import KeyframeSelector
from dslam.frontend.odometry import Odometry
from dslam.frontend.submaps import height_grid, submap_messages
from dslam.gnss import GnssObs, to_enu
from dslam.loops.detector import LoopDetector
from dslam.mapping.robot_map import make_map
from dslam.maps.heightgrid import HeightGrid
from dslam.net.journal import NullJournal

log = logging.getLogger(__name__)


class Robot:
    def __init__(self, name: str, cfg: DslamConfig, bus: Bus):
        self.name, self.cfg, self.bus = name, cfg, bus
        self.odom = Odometry(cfg.odometry, name)
        self.selector = KeyframeSelector(cfg.keyframes)
        self.covariance = np.diag([cfg.comm.pose_sigma_rad**2] * 3 + [cfg.comm.pose_sigma_m**2] * 3)
        self.times: list[float] = []
        self.submap_bytes: dict[str, list[int]] = defaultdict(list)
        self.peer_submaps: dict[str, dict[int, Message]] = defaultdict(dict)
        self.rejected: Counter[str] = Counter()
        self.stages_s: Counter[str] = Counter()
        self.loops = LoopDetector(cfg.loops) if cfg.loops.enabled else None
        self.backend = make_backend(cfg.backend)
        self._fed_loops: set[tuple[str, int, int]] = set()
        self.loops_removed = 0
        self.reference = cfg.backend.reference or cfg.robots[0].name
        self.map = make_map(name, cfg.mapping)
        self.journal = NullJournal()  # a networked robot journals what builds its state (dslam.net.journal)
        self.replaying = False  # while a checkpoint is replayed: nothing is published
        self.joined_at_s: float | None = None  # robot clock at the first keyframe placed in the shared frame
        for v in cfg.comm.send:
            bus.subscribe(name, TOPIC[v.kind], self.on_message)

    @property
    def keyframes(self):
        return self.selector.keyframes

    # -- own data ------------------------------------------------------------------------------------
    def step(self, frame: Frame) -> None:
        t0 = time.perf_counter()
        pose, deskewed = self.odom.register(frame)
        self.times.append(frame.t)
        t1 = time.perf_counter()
        self.stages_s["odometry"] += t1 - t0
        # Without deskewing the raw scan is the registered one and keeps its per-point labels.
        points, labels = (deskewed, None) if self.cfg.odometry.data.deskew else (frame.points, frame.labels)
        nested = self._nested()  # stages timed inside _publish, counted apart
        kf = self.selector.offer(frame.index, frame.t, pose, points, labels, frame.gnss)
        if kf is not None:
            self.journal.keyframe(kf)
            self._publish(kf)
        nested = self._nested() - nested
        t2 = time.perf_counter()
        self.stages_s["keyframes_submaps"] += t2 - t1 - nested
        self.map.on_scan(frame.index, pose, points)
        self.stages_s["mapping"] += time.perf_counter() - t2

    def _nested(self) -> float:
        return sum(self.stages_s[k] for k in ("loops", "encode", "mapping", "backend"))

    def _publish(self, kf) -> None:
        grid, stacked = height_grid(self.keyframes, self.cfg.grid)
        t0 = time.perf_counter()
        self.map.on_keyframe(kf, grid)
        self.stages_s["mapping"] += time.perf_counter() - t0
        if self.backend is not None:
            t0 = time.perf_counter()
            self.backend.add_keyframe(kf.id, kf.T_odom_lidar, self._gnss(kf.gnss))
            self.stages_s["backend"] += time.perf_counter() - t0
        if self.loops is not None:
            t0 = time.perf_counter()
            self.loops.add_own(kf.id, grid, kf.T_odom_lidar, stacked)
            self.stages_s["loops"] += time.perf_counter() - t0
            self._feed_backend()
        if self.joined_at_s is None and self.T_reference_own() is not None:
            self.joined_at_s = kf.t
        t0 = time.perf_counter()
        self.map.follow(self.T_reference_own(), *self._estimate())  # the map follows the back end
        self.stages_s["mapping"] += time.perf_counter() - t0
        header = Header(self.name, kf.id, kf.t, self._sent_pose(kf), self.covariance, kf.gnss)
        msgs = submap_messages(header, self.keyframes, grid)
        t0 = time.perf_counter()
        for v in dict.fromkeys(list(self.cfg.comm.send) + list(self.cfg.comm.measure)):
            data = encode(msgs[v.value])
            self.submap_bytes[v.value].append(len(data))
            if v in self.cfg.comm.send and not self.replaying:
                self.bus.publish(self.name, TOPIC[v.kind], data, kf.t)
        self.stages_s["encode"] += time.perf_counter() - t0

    # -- peers ---------------------------------------------------------------------------------------
    def on_message(self, sender: str, payload: bytes, t: float) -> None:
        try:
            msg = decode(payload)
        except DecodeError as e:
            self.rejected[type(e).__name__] += 1
            log.warning("%s: dropped a message from %s: %s", self.name, sender, e)
            return
        if msg.header.robot != sender:
            self.rejected["SenderMismatch"] += 1
            log.warning("%s: dropped a message from %s claiming to be %s", self.name, sender, msg.header.robot)
            return
        self.peer_submaps[sender][msg.header.keyframe_id] = msg
        self.journal.message(sender, payload, t)
        if self.backend is not None and (fix := self._gnss(msg.header.gnss)) is not None:
            t0 = time.perf_counter()
            self.backend.add_peer_gnss(sender, msg.header.T_odom_lidar, fix)
            self.stages_s["backend"] += time.perf_counter() - t0
        if isinstance(msg, (Submap25D, Submap2D)):
            if isinstance(msg, Submap25D):
                grid = HeightGrid(msg.heights, msg.free, msg.cell_m)
            else:
                grid = HeightGrid(*heights_from_occupancy(msg.occupancy), msg.cell_m)
            t0 = time.perf_counter()
            self.map.on_peer_submap(sender, msg.header.keyframe_id, grid, msg.header.T_odom_lidar)
            self.stages_s["mapping"] += time.perf_counter() - t0
        if self.loops is not None and isinstance(msg, (Submap25D, Submap2D)):
            t0 = time.perf_counter()
            self.loops.add_peer(sender, msg.header.keyframe_id, grid, msg.header.T_odom_lidar)
            self.stages_s["loops"] += time.perf_counter() - t0
            self._feed_backend()

    def _sent_pose(self, kf) -> np.ndarray:
        """The pose sent with keyframe ``kf``'s submap (``comm.pose``): odometry, or the back end's estimate.
        With GNSS the estimate follows the fixes, so a peer can place it with one rigid frame transform."""
        if self.cfg.comm.pose is PoseSource.ESTIMATE and self.backend is not None:
            return self.backend.estimate[kf.id]
        return kf.T_odom_lidar

    def _gnss(self, fix) -> GnssObs | None:
        """A fix in the team's ENU frame, when there is one and the robot uses fixes (``gnss.use``)."""
        return to_enu(fix, self.cfg.gnss.datum) if fix is not None and self.cfg.gnss.use else None

    def _feed_backend(self) -> None:
        """Keep the back end's loops equal to PCM's accepted set: add new ones, remove those PCM dropped."""
        if self.backend is None or not self.keyframes:
            return
        t0 = time.perf_counter()
        accepted = {}
        for peer in list(self.loops.pcm):
            for loop in self.loops.accepted(peer):
                accepted[(peer, loop.i, loop.j)] = loop
        for key in sorted(self._fed_loops - accepted.keys()):
            self._fed_loops.discard(key)
            self.loops_removed += self.backend.remove_loop(key)
        for key, loop in accepted.items():
            if key not in self._fed_loops and loop.i in self.backend.estimate:
                self._fed_loops.add(key)
                self.backend.add_loop(key[0], loop.i, loop.T_odom_peer, loop.T_own_peer, j=loop.j, loop_id=key)
        self.stages_s["backend"] += time.perf_counter() - t0

    def finish(self) -> None:
        """End of the robot's data: decide what waits for later scans and place the map with the final
        estimate."""
        t0 = time.perf_counter()
        self.map.finish()
        self.refresh_map()
        self.stages_s["mapping"] += time.perf_counter() - t0

    def _estimate(self) -> tuple[dict, dict]:
        own = self.backend.trajectory() if self.backend is not None else {k.id: k.T_odom_lidar for k in self.keyframes}
        frames = {p: self.backend.frame_transform(p) for p in self.backend.peers} if self.backend is not None else {}
        return own, frames

    def refresh_map(self) -> None:
        """Move the global map to the current estimate (shared frame once a loop reaches the reference)."""
        self.map.refresh(self.T_reference_own(), *self._estimate())

    # -- results -------------------------------------------------------------------------------------
    @property
    def poses(self) -> np.ndarray:
        """Odometry ``T_odom_lidar`` of every frame."""
        return np.array(self.odom.poses)

    def corrected_poses(self) -> np.ndarray:
        """Every frame's pose after the back end: odometry re-anchored on its latest keyframe's estimate."""
        odom = self.poses
        if self.backend is None or not self.keyframes:
            return odom
        est = self.backend.trajectory()
        out = odom.copy()
        kfs = sorted(self.keyframes, key=lambda k: k.frame_index)
        starts = [k.frame_index for k in kfs]
        for f in range(len(odom)):
            idx = np.searchsorted(starts, f, side="right") - 1
            if idx < 0:
                continue
            kf = kfs[idx]
            out[f] = est[kf.id] @ np.linalg.inv(kf.T_odom_lidar) @ odom[f]
        return out

    def T_reference_own(self) -> np.ndarray | None:
        """Pose of this robot's odometry frame in the reference robot's, or None before a loop with it."""
        if self.name == self.reference:
            return np.eye(4)
        if self.backend is None:
            return None
        T = self.backend.frame_transform(self.reference)
        return None if T is None else np.linalg.inv(T)

    def summary(self) -> dict:
        return {
            "frames": len(self.times),
            "keyframes": len(self.keyframes),
            "empty_frames": self.odom.empty_frames,
            "submaps_received": {s: len(m) for s, m in self.peer_submaps.items()},
            "messages_rejected": dict(self.rejected),
            "loops_in_backend": len(self._fed_loops),
            "loops_accepted": sorted([peer, int(i), int(j)] for peer, i, j in self._fed_loops),
            "loops_removed_from_backend": self.loops_removed,
            "joined_shared_frame_at_s": self.joined_at_s,
            "gnss_fixes": {"own": sum(kf.gnss is not None for kf in self.keyframes),
                           "peers": sum(m.header.gnss is not None for s in self.peer_submaps.values() for m in s.values())},
        }
