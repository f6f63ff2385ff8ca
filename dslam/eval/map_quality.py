"""Map figures against the simulator's truth: dynamic point removal by the per-point labels, distance of
map points to the world mesh, the landmark test (distances between pole pairs), and the map's size.

Frames: maps are in the shared frame (the reference robot's odometry frame); ``T_world_shared`` places
them in the world of the mesh (the reference robot's true start pose), so pose errors count.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d

from dslam.core.frame import PointLabel
from dslam.core.geometry import transform_points
from dslam.mapping.robot_map import CROSS_ROBOT, MOTION


def dynamic_removal(points, name: str) -> dict:
    """Share of the robot's own labelled points removed, by class (:class:`PointLabel`: static, dynamic,
    changed: parked cars that came or left, and mixed returns off every surface, which a map should lose
    too), frame-to-frame only and with eq. 5 (``points``: the robot's
    :class:`dslam.mapping.global_map.GlobalMap`)."""
    labels, motion, both = [], [], []
    for (robot, _), a in points.anchors.items():
        if robot != name or a.labels is None:
            continue
        labels.append(a.labels)
        motion.append(a.reasons.get(MOTION, np.zeros(len(a.points), bool)))
        both.append(a.removed)
    if not labels:
        return {}
    lab, mo, bo = (np.concatenate(x) for x in (labels, motion, both))
    out = {"points": int(len(lab))}
    out.update({f"{c.name.lower()}_points": int((lab == c).sum())
                for c in PointLabel if c is not PointLabel.STATIC})
    for rule, mask in (("frame_to_frame", mo), ("with_multi_robot", bo)):
        out[rule] = {f"{c.name.lower()}_removed": float(mask[lab == c].mean()) if (lab == c).any() else None
                     for c in PointLabel}
    cross = np.concatenate([a.reasons.get(CROSS_ROBOT, np.zeros(len(a.points), bool))
                            for (r, _), a in points.anchors.items() if r == name and a.labels is not None])
    out["cleared_by_multi_robot_only"] = int((cross & ~mo).sum())
    return out


def _scene(vertices: np.ndarray, triangles: np.ndarray) -> o3d.t.geometry.RaycastingScene:
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(vertices.astype(np.float32)),
                        o3d.core.Tensor(triangles.astype(np.uint32)))
    return scene


def surface_distances(points_world: np.ndarray, vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Unsigned distance (m) from each point to the nearest triangle of the mesh (open3d ray casting)."""
    q = o3d.core.Tensor(points_world.astype(np.float32))
    return _scene(vertices, triangles).compute_distance(q).numpy()


def nearest_surfaces(points_world: np.ndarray, world) -> tuple[np.ndarray, np.ndarray]:
    """(distance (N,) m, surface kind (N,)) of each point's nearest triangle of the simulated ``world``
    (its ``kinds``, :class:`dslam.sim.surfaces.Surface` values), from one scene."""
    scene = _scene(world.vertices, world.triangles)
    q = o3d.core.Tensor(np.asarray(points_world, np.float32))
    prim = scene.compute_closest_points(q)["primitive_ids"].numpy()
    return scene.compute_distance(q).numpy(), np.asarray(world.kinds)[prim]


def accuracy(points_world: np.ndarray, world) -> dict:
    if len(points_world) == 0:
        return {"points": 0}
    d = surface_distances(points_world, world.vertices, world.triangles)
    return {"points": int(len(d)), "median_m": float(np.median(d)), "p95_m": float(np.percentile(d, 95)),
            "share_within_0.3_m": float((d < 0.3).mean())}


def _pole_in_map(points_world: np.ndarray, base: np.ndarray, radius: float, tree) -> np.ndarray | None:
    """The pole's base (x, y) in the map: centre of map points 1-3 m above the true base, within radius."""
    idx = tree.query_ball_point(base[:2], radius)
    if len(idx) < 5:
        return None
    p = points_world[idx]
    p = p[(p[:, 2] > base[2] + 1.0) & (p[:, 2] < base[2] + 3.0)]
    return p[:, :2].mean(axis=0) if len(p) >= 5 else None


def landmark_test(points_world: np.ndarray, poles: np.ndarray, pairs: int = 5, radius: float = 1.0) -> dict:
    """The paper's landmark test: distances between ``pairs`` pairs of pole bases, map against truth.

    Poles seen in the map are spread by farthest-point sampling and paired in order, so pairs span the map."""
    from scipy.spatial import cKDTree

    if len(points_world) == 0 or len(poles) == 0:
        return {"pairs": []}
    tree = cKDTree(points_world[:, :2])
    found = [(p, m) for p in poles if (m := _pole_in_map(points_world, p, radius, tree)) is not None]
    if len(found) < 2:
        return {"pairs": [], "poles_found": len(found)}
    truth = np.array([p[:2] for p, _ in found])
    chosen = [0]
    while len(chosen) < min(2 * pairs, len(found)):
        d = np.min(np.linalg.norm(truth[:, None] - truth[chosen][None], axis=2), axis=1)
        chosen.append(int(np.argmax(d)))
    rows = []
    for a, b in zip(chosen[0::2], chosen[1::2]):
        true_d = float(np.linalg.norm(found[a][0][:2] - found[b][0][:2]))
        map_d = float(np.linalg.norm(found[a][1] - found[b][1]))
        rows.append({"true_m": true_d, "map_m": map_d, "error_m": abs(map_d - true_d)})
    return {"pairs": rows, "mean_error_m": float(np.mean([r["error_m"] for r in rows])),
            "poles_found": len(found)}


def to_world(points_shared: np.ndarray, T_world_shared: np.ndarray) -> np.ndarray:
    return transform_points(T_world_shared, points_shared)
