"""A team's run as a rerun recording (``rerun-sdk``, the optional extra ``viewer``): every robot's
trajectory in the shared frame, the merged map, loops as lines and the robots' submaps, over the
``time`` timeline (seconds on the robots' clocks, which start together).

Entity paths: ``world/<r>/path`` (the whole trajectory, static) and ``world/<r>/pose`` (the keyframe at
each time), ``world/<r>/submap`` (the occupied cells of a keyframe's 2.5D grid, every ``submap_every``-th
keyframe), ``world/loops/inter`` and ``world/loops/intra`` (one segment per loop, from the time its
later keyframe was made), ``world/map/<r>`` (the robot's voxel-filtered global map, static). ``world`` is
the reference robot's odometry frame; a robot that never joined it is drawn under ``own/<r>``, in its own.
Poses are ``T_<to>_<from>`` 4x4, metres.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from dslam.core.errors import DataError
from dslam.core.geometry import transform_points
from dslam.results.records import Run

log = logging.getLogger(__name__)

COLOURS = np.array([[228, 26, 28], [55, 126, 184], [77, 175, 74], [152, 78, 163], [255, 127, 0],
                    [166, 86, 40], [247, 129, 191], [153, 153, 153]], np.uint8)
MAX_MAP_POINTS = 2_000_000  # per robot; a larger map is subsampled evenly


def rerun():
    """The rerun module, or a :class:`DataError` saying how to install it."""
    try:
        import rerun as rr
    except ImportError as e:
        raise DataError("the viewer needs rerun-sdk: pip install 'dslam[viewer]'") from e
    return rr


def recording(path: str | Path | None = None, spawn: bool = False):
    """A rerun recording stream saving to ``path`` (``.rrd``) and/or shown in a spawned viewer."""
    rr = rerun()
    rec = rr.RecordingStream("dslam")
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        rec.save(str(path))
    if spawn:
        rec.spawn(connect=path is None)
    return rec


def finish(rec) -> None:
    """Write out what is buffered and close the file (the .rrd gets its footer)."""
    rec.flush()
    rec.disconnect()


def colour(k: int) -> np.ndarray:
    return COLOURS[k % len(COLOURS)]


def submap_points(grid, T_world_kf: np.ndarray) -> np.ndarray:
    """The occupied cells of a 2.5D grid as points (cell centre, height above the keyframe's ground) in the
    frame ``T_world_kf`` places the keyframe in."""
    ok = np.isfinite(grid.heights) & (grid.heights > 0.2)
    xy = grid.centres()[ok]
    z = grid.heights[ok] + (grid.ground[ok] if grid.ground is not None else -1.73)
    return transform_points(T_world_kf, np.c_[xy, z])


def log_run(rec, run: Run, maps: dict[str, np.ndarray] | None = None, submap_every: int = 5) -> None:
    """Everything of a finished run into ``rec``: trajectories, keyframe poses over time, loops, submaps
    and (``maps``: robot -> points in its frame, as ``maps/<r>_map.ply`` holds them) the global maps."""
    rr = rerun()
    place = {n: r.T_reference_own for n, r in run.robots.items()}
    kf_pose, kf_time = {}, {}
    for k, (name, r) in enumerate(run.robots.items()):
        T = place[name] if place[name] is not None else np.eye(4)
        root = f"world/{name}" if place[name] is not None else f"own/{name}"
        path = T[None] @ r.corrected
        rec.log(f"{root}/path", rr.LineStrips3D([path[:, :3, 3]], colors=[colour(k)]), static=True)
        grids = r.loops.own_grids if r.loops is not None else {}
        for n, (kid, t) in enumerate(zip(r.keyframes.ids.tolist(), r.keyframes.t.tolist())):
            T_world_kf = T @ r.estimate.get(kid, r.keyframes.T_odom_lidar[n])
            kf_pose[(name, kid)], kf_time[(name, kid)] = T_world_kf, t
            rec.set_time("time", duration=float(t))
            rec.log(f"{root}/pose", rr.Points3D([T_world_kf[:3, 3]], colors=[colour(k)], radii=1.0))
            if kid in grids and n % submap_every == 0:
                rec.log(f"{root}/submap", rr.Points3D(submap_points(grids[kid], T_world_kf),
                                                      colors=[colour(k)], radii=0.15))
    for name, r in run.robots.items():
        if r.loops is None:
            continue
        for peer in r.loops.sources(name):
            for loop in r.loops.accepted(peer):
                a, b = (name, int(loop.i)), (peer, int(loop.j))
                if a not in kf_pose or b not in kf_pose:
                    continue  # a peer outside this folder
                rec.set_time("time", duration=float(max(kf_time[a], kf_time[b])))
                kind = "intra" if peer == name else "inter"
                rec.log(f"world/loops/{kind}/{name}_{loop.i}_{peer}_{loop.j}",
                        rr.LineStrips3D([[kf_pose[a][:3, 3], kf_pose[b][:3, 3]]],
                                        colors=[[255, 200, 0] if kind == "inter" else [0, 200, 255]]))
    for k, (name, pts) in enumerate((maps or {}).items()):
        if len(pts) > MAX_MAP_POINTS:
            pts = pts[:: int(np.ceil(len(pts) / MAX_MAP_POINTS))]
        rec.log(f"world/map/{name}", rr.Points3D(pts, colors=[colour(k)], radii=0.05), static=True)


def read_maps(out: Path) -> dict[str, np.ndarray]:
    """The robots' global maps of a results folder (``maps/<r>_map.ply``), by robot."""
    from dslam.io.map_files import read_cloud

    return {p.name[: -len("_map.ply")]: read_cloud(p) for p in sorted((out / "maps").glob("*_map.ply"))}
