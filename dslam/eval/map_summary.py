"""``summary.json`` -> ``map``: per robot, its global map's size and growth, dynamic point removal, and
(on simulated data) accuracy against the world mesh and the landmark test; plus the map exports."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np

from dslam.core.geometry import align_xyz_yaw, path_length, transform_points
from dslam.eval.joint import shared_frame_tracks
from dslam.eval.map_quality import accuracy, dynamic_removal, landmark_test, to_world
from dslam.io.map_files import occupancy_from_raster, write_cloud, write_height_png, write_ros_map
from dslam.results.records import RobotResult, Run, Truth

log = logging.getLogger(__name__)


def growth(robot: RobotResult, checkpoints: int = 8) -> list[dict]:
    """Map points and memory after the first k own keyframes, against distance driven (m)."""
    m = robot.map.points()
    own = sorted(k for (r, k) in m.anchors if r == robot.name)
    if not own:
        return []
    positions = robot.keyframes.positions()
    out = []
    for k in np.unique(np.linspace(1, len(own), checkpoints).astype(int)):
        n = len(m.cloud(keys={(robot.name, i) for i in own[:k]}))
        dist = path_length(np.array([positions[i] for i in own[:k] if i in positions]))[-1]
        out.append({"keyframes": int(k), "distance_m": float(dist), "map_points": int(n)})
    return out


def world_from_shared(run: Run) -> np.ndarray | None:
    """``T_world_shared``: the reference robot's true start, times one alignment of all robots'
    shared-frame trajectories to the truth (x, y, z and yaw: the shared frame's own offset is a choice of
    gauge, not a map error; roll and pitch are not fitted, so a tilted map counts)."""
    ref = run.reference
    if ref not in run.truth:
        return None
    T_world_start = run.truth[ref].T_world_start
    est, _, gt = shared_frame_tracks(run)
    if not gt:
        return T_world_start
    names = sorted(gt)
    A = align_xyz_yaw(np.concatenate([est[n][:, :3, 3] for n in names]),
                      np.concatenate([gt[n][:, :3, 3] for n in names]))
    return T_world_start @ A


def own_frame_accuracy(robot: RobotResult, truth: Truth | None, world) -> dict:
    """Accuracy of the robot's own points placed by its own estimate and aligned to the truth alone: the
    mapping chain's quality without the error of the inter-robot alignment."""
    if truth is None or not len(robot.keyframes):
        return {}
    est = robot.estimate
    frames = dict(zip(robot.keyframes.ids.tolist(), robot.keyframes.frame_index.tolist()))
    anchors = robot.map.anchors
    ids = [k for (r, k) in anchors if r == robot.name and k in est]
    if not ids:
        return {}
    A = align_xyz_yaw(np.array([est[k][:3, 3] for k in ids]),
                      np.array([truth.gt_poses[frames[k]][:3, 3] for k in ids]))
    parts = []
    for k in ids:
        a = anchors[(robot.name, k)]
        parts.append(transform_points(truth.T_world_start @ A @ est[k], a.points[~a.removed].astype(float)))
    pts = np.vstack(parts)
    pts = pts[:: max(1, len(pts) // 1_000_000)]
    return accuracy(pts, world)


def map_summary(run: Run, world=None) -> dict:
    T_world_shared = world_from_shared(run)
    out = {}
    for robot in run.robots.values():
        if robot.map is None:
            continue
        m = robot.map.points()
        t0 = time.perf_counter()
        cloud = m.cloud()
        entry = {"frame": "shared" if robot.in_shared_frame else "own",
                 "anchors": len(m.anchors), "raw_points": m.raw_points(), "map_points": int(len(cloud)),
                 "memory_mb": robot.map.memory_bytes / 2**20, "voxel_m": m.p.voxel_m,
                 "cloud_ms": 1000 * (time.perf_counter() - t0), "anchors_retransformed": m.retransformed,
                 "follow_ms": {"mean": float(np.mean(m.update_ms)) if m.update_ms else None,
                               "p99": float(np.percentile(m.update_ms, 99)) if m.update_ms else None,
                               "calls": len(m.update_ms)},
                 "growth": growth(robot)}
        km = entry["growth"][-1]["distance_m"] / 1000 if entry["growth"] else 0.0
        entry["bytes_per_map_point"] = robot.map.memory_bytes / max(len(cloud), 1)
        entry["memory_mb_per_km"] = entry["memory_mb"] / km if km > 0 else None
        entry["dynamic"] = dynamic_removal(m, robot.name)
        if world is not None and T_world_shared is not None and entry["frame"] == "shared":
            own = to_world(m.cloud({robot.name}), T_world_shared)
            peers = to_world(m.cloud(set(run.robots) - {robot.name}), T_world_shared)
            entry["accuracy_own_points"] = accuracy(own, world)
            entry["accuracy_peer_columns"] = accuracy(peers, world)
            entry["landmarks"] = landmark_test(to_world(cloud, T_world_shared), world.poles)
        if world is not None:
            entry["accuracy_own_points_own_frame"] = own_frame_accuracy(
                robot, run.truth.get(robot.name), world)
        out[robot.name] = entry
    return out


def write_map_exports(out_dir: Path, run: Run) -> list[Path]:
    """Per robot: ``maps/<robot>_map.ply`` and ``.pcd``, ``<robot>_height.png``,
    ``<robot>_occupancy.pgm/.yaml``."""
    written = []
    for robot in run.robots.values():
        if robot.map is None:
            continue
        cloud = robot.map.points().cloud()
        base = out_dir / "maps" / robot.name
        written += [write_cloud(f"{base}_map.ply", cloud), write_cloud(f"{base}_map.pcd", cloud)]
        r = robot.map.raster
        if r is not None:
            written.append(write_height_png(f"{base}_height.png", r.heights, r.cell_m,
                                            f"{robot.name}: height map"))
            seen_free = (np.logical_or.reduce(list(r.free_by.values())) if r.free_by
                         else np.zeros(r.heights.shape, bool))
            heights = np.where(seen_free, np.nan, r.heights)  # eq. 5: a place seen free is free
            occupancy = occupancy_from_raster(heights, seen_free, r.cell_m, r.origin_xy)
            written += list(write_ros_map(f"{base}_occupancy", occupancy))
    return written
