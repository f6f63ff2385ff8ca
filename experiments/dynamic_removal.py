"""Which points dynamic point removal takes, against the simulator's truth: the motion filter (eq. 4, frame
to frame) alone, on a window of simulated scans with ground-truth poses, so that nothing but the filter
and the scans counts. Keyframes are made as a robot makes them (``keyframes``: 4 m or 20 degrees apart,
0.5 m voxels), their points kept within the map's 50 m, their heights taken over the local ground of the
keyframe's stacked cloud (the ground guard, :mod:`dslam.grids.ground`).

    python experiments/dynamic_removal.py [--config configs/kitti08_quick.yaml] [--start 1000] [--stop 1300]
        [--trajectory RUN/robots/r0/trajectory.npz --from-run poses|keyframes|both]

``--trajectory`` takes what a run's robot used instead, for the frames from ``--start`` (the robot's
first frame): its odometry poses, the frames its keyframes were made at, or both; a run's map figure
set beside this one's then says whether the poses or the keyframes made the difference. The breakdown
by surface places the points with the ground-truth poses either way.

Tabulates the share removed of each label (static, dynamic, changed, mixed returns), the static points
removed by their distance to the true surface and by the surface they lie nearest, and the dynamic
points missed by range; by label and by surface also the share above the ground guard (the points
tested at all). Writes ``dynamic_removal.md``.
"""

from __future__ import annotations

import sys
import zipfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from common import RESULTS, command_line, publish  # noqa: E402

from dslam.core.frame import PointLabel  # noqa: E402
from dslam.core.geometry import transform_points  # noqa: E402
from dslam.frontend.keyframes import KeyframeSelector  # noqa: E402
from dslam.frontend.submaps import height_grid  # noqa: E402
from dslam.grids.ground import ground_heights  # noqa: E402
from dslam.mapping.dynamic import MotionFilter  # noqa: E402

DISTANCE_BINS_M = (0.0, 0.1, 0.3, 1.0, np.inf)
RANGE_BINS_M = (0.0, 15.0, 30.0, 40.0, 50.0)


class _KeyframesAt(KeyframeSelector):
    """Keyframes at the given frames (those a run's robot made), whatever the poses say."""

    def __init__(self, params, frames: set[int]):
        super().__init__(params)
        self.frames = frames

    def offer(self, frame_index: int, *args, **kwargs):
        return super().offer(frame_index, *args, **kwargs) if frame_index in self.frames else None

    def is_keyframe(self, T_odom_lidar: np.ndarray) -> bool:
        return True  # offer has already asked for the frame


def decide(ds, cfg, start: int, stop: int, on_evidence=None, poses: np.ndarray | None = None,
           keyframe_frames: set[int] | None = None, phase: int = 0) -> tuple[list, dict]:
    """The keyframes of frames [start, stop), with their ``dynamic`` flags, and each keyframe's points'
    heights over the local ground (by keyframe id). ``on_evidence``: :class:`MotionFilter`'s hook.
    ``poses`` (stop - start, 4, 4): the frames' poses instead of the ground truth (a run's odometry);
    ``keyframe_frames``: make the keyframes at these frames (dataset indices) instead of by distance;
    ``phase``: the first keyframe no earlier than frame ``start + phase`` (the scans before it still
    count), so that the keyframes fall on other frames."""
    selector = (KeyframeSelector(cfg.keyframes) if keyframe_frames is None
                else _KeyframesAt(cfg.keyframes, keyframe_frames))
    motion = MotionFilter(cfg.mapping.motion_filter, on_evidence)
    decided, heights = [], {}
    for i in range(start, stop):
        f, T = ds.frame(i), (ds.gt_poses[i] if poses is None else poses[i - start])
        decided += motion.add_scan(i, T, f.points)
        kf = selector.offer(i, f.t, T, f.points, f.labels) if i >= start + phase else None
        if kf is None:
            continue
        near = np.linalg.norm(kf.cloud, axis=1) <= cfg.mapping.points.max_range_m
        kf.cloud, kf.labels = kf.cloud[near], kf.labels[near]
        grid, stacked = height_grid(selector.keyframes, cfg.grid)
        heights[kf.id] = ground_heights(kf.cloud, grid, stacked, cfg.mapping.ground)
        motion.add_keyframe(kf, heights[kf.id])
    return decided + motion.finish(), heights


def from_run(path: Path | None, what: str, start: int, stop: int) -> tuple[np.ndarray | None, set | None]:
    """(odometry poses of frames [start, stop), keyframe frames as dataset indices) of a run's robot whose
    first frame is ``start`` (``trajectory.npz``), each only if ``what`` asks for it; (None, None) with
    no ``path``."""
    if path is None:
        return None, None
    try:
        t = np.load(path)
        odometry, kf_frames = t["odometry"], t["kf_frame_index"]
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        raise SystemExit(f"{path}: not a run's trajectory.npz with odometry and kf_frame_index "
                         f"({type(e).__name__}: {e})") from None
    if len(odometry) < stop - start:
        raise SystemExit(f"{path}: {len(odometry)} frames, fewer than the {stop - start} of frames "
                         f"[{start}, {stop})")
    poses = odometry[: stop - start] if what in ("poses", "both") else None
    frames = {start + int(k) for k in kf_frames} if what in ("keyframes", "both") else None
    return poses, frames


def breakdown(decided: list, world, heights: dict, guard_m: float) -> dict:
    """Removal by label; static removal by distance to the true surface and by nearest surface; missed
    dynamic points by range; with each the share of points above the ground guard (``guard_m`` over
    the local ground), the only ones tested."""
    from dslam.eval.map_quality import nearest_surfaces
    from dslam.sim.surfaces import Surface

    lab = np.concatenate([k.labels for k in decided])
    removed = np.concatenate([k.dynamic for k in decided])
    above = np.concatenate([heights[k.id] > guard_m for k in decided])
    rng = np.concatenate([np.linalg.norm(k.cloud, axis=1) for k in decided])
    pts = np.concatenate([transform_points(k.T_odom_lidar, k.cloud) for k in decided])
    dist, kind = nearest_surfaces(pts, world)
    static = lab == PointLabel.STATIC
    out = {"labels": {c.name.lower(): (int((lab == c).sum()), _share(removed[lab == c]),
                                       _share(above[lab == c])) for c in PointLabel}}
    out["static_by_distance"] = [(lo, hi, int((static & (dist >= lo) & (dist < hi)).sum()),
                                  _share(removed[static & (dist >= lo) & (dist < hi)]))
                                 for lo, hi in zip(DISTANCE_BINS_M[:-1], DISTANCE_BINS_M[1:])]
    out["static_by_surface"] = [(Surface(k).name.lower(), int((static & (kind == k)).sum()),
                                 _share(removed[static & (kind == k)]), _share(above[static & (kind == k)]))
                                for k in np.unique(kind[static])]
    dyn = lab == PointLabel.DYNAMIC
    out["dynamic_by_range"] = [(lo, hi, int((dyn & (rng >= lo) & (rng < hi)).sum()),
                                _share(removed[dyn & (rng >= lo) & (rng < hi)]))
                               for lo, hi in zip(RANGE_BINS_M[:-1], RANGE_BINS_M[1:])]
    return out


def _share(mask: np.ndarray) -> float | None:
    return float(mask.mean()) if len(mask) else None


def _pct(v: float | None) -> str:
    return "n/a" if v is None else f"{100 * v:.2f} %"


RUN_PARTS = {"poses": "a run's odometry poses and the keyframes they make",
             "keyframes": "ground-truth poses and a run's keyframes",
             "both": "a run's odometry poses and keyframes"}  # what --from-run takes, for the table's header


def table(b: dict, command: str, poses: str = "ground-truth poses") -> str:
    lines = [f"# Dynamic point removal against the truth\n\n`{command}`\n",
             f"Frame to frame (eq. 4) alone, {poses}.\n",
             "| label | points | removed | above the ground guard |", "|---|---|---|---|"]
    lines += [f"| {name} | {n} | {_pct(s)} | {_pct(a)} |" for name, (n, s, a) in b["labels"].items()]
    lines += ["\nStatic points by their distance to the true surface:\n",
              "| distance [m] | points | removed |", "|---|---|---|"]
    lines += [f"| {lo:g}-{hi:g} | {n} | {_pct(s)} |" for lo, hi, n, s in b["static_by_distance"]]
    lines += ["\nStatic points by the surface they lie nearest:\n",
              "| surface | points | removed | above the ground guard |", "|---|---|---|---|"]
    lines += [f"| {name} | {n} | {_pct(s)} | {_pct(a)} |" for name, n, s, a in b["static_by_surface"]]
    lines += ["\nDynamic points by range from the keyframe:\n", "| range [m] | points | removed |",
              "|---|---|---|"]
    lines += [f"| {lo:g}-{hi:g} | {n} | {_pct(s)} |" for lo, hi, n, s in b["dynamic_by_range"]]
    return "\n".join(lines) + "\n"


def simulator_parser(doc: str, config: str):
    """The options of a script on the simulator's truth: ``--config``, ``--set``, ``--out``."""
    import argparse

    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--config", type=Path, default=Path(config))
    ap.add_argument("--set", dest="overrides", action="append", default=[], help="dotted.key=value")
    ap.add_argument("--out", type=Path, default=RESULTS)
    return ap


def simulated(a, script: str):
    """(config, dataset) of the parsed options ``a``; exits naming ``script`` unless it is the simulator."""
    from dslam.config import load_config
    from dslam.datasets.registry import build_dataset

    cfg = load_config(a.config, a.overrides)
    ds = build_dataset(cfg.dataset)
    if ds.gt_poses is None or getattr(ds, "world", None) is None:
        raise SystemExit(f"{a.config}: {script} needs the simulator (ground truth and world)")
    return cfg, ds


def main(argv=None) -> None:
    ap = simulator_parser(__doc__, "configs/kitti08_quick.yaml")
    ap.add_argument("--start", type=int, default=1000)
    ap.add_argument("--stop", type=int, default=1300)
    ap.add_argument("--trajectory", type=Path, help="a run's robots/<name>/trajectory.npz")
    ap.add_argument("--from-run", choices=("poses", "keyframes", "both"), default="both",
                    help="what of --trajectory to use")
    a = ap.parse_args(argv)
    cfg, ds = simulated(a, "dynamic_removal.py")
    stop = min(a.stop, len(ds))
    poses, frames = from_run(a.trajectory, a.from_run, a.start, stop)
    decided, heights = decide(ds, cfg, a.start, stop, poses=poses, keyframe_frames=frames)
    for k in decided:  # the breakdown by surface places the points in the world
        k.T_odom_lidar = ds.gt_poses[k.frame_index]
    b = breakdown(decided, ds.world, heights, cfg.mapping.motion_filter.min_height_m)
    what = "ground-truth poses" if a.trajectory is None else RUN_PARTS[a.from_run]
    publish(a.out, "dynamic_removal", table(b, command_line(), what))


if __name__ == "__main__":
    main()
