"""What the multi-robot rule (eq. 5) removes from a finished run's map, and what it would remove with a
wider margin around the observing robot's obstacles, or with a peer's empty cells counted only where
its rays went on past them (``mapping.free_seen_through``), replayed from the run's own grids and final
poses.

    python experiments/eq5_margin.py --run results [--margins 3 4]

For every robot: its points removed by label (static, dynamic, changed), frame to frame and with eq. 5,
at the run's margin (``mapping.free_margin_cells``; 1 in runs from before the key) and at each wider one,
and, for a run without it, seen through at the run's margin;
and the static points that eq. 5 alone removed at the run's margin, by the surface they lie nearest and
their height over the true terrain (simulated runs). A wider margin only takes free cells away, so the
points it clears are those of the run that still lie in a free cell of another robot: the replay needs no
heights over the ground; the same holds of seeing through, which only takes free cells away too. Writes
``eq5_margin.md``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
import yaml  # noqa: E402
from common import RESULTS, command_line, publish  # noqa: E402

from dslam.core.frame import PointLabel  # noqa: E402
from dslam.eval.map_quality import dynamic_removal, nearest_surfaces  # noqa: E402
from dslam.mapping.height_map import GlobalHeightMap, cleared_by_others  # noqa: E402
from dslam.mapping.robot_map import CROSS_ROBOT, MOTION, MapConfig  # noqa: E402
from dslam.results.store import read_run  # noqa: E402

LABELS = (PointLabel.STATIC, PointLabel.DYNAMIC, PointLabel.CHANGED)
HEIGHT_BINS_M = (-np.inf, 0.6, 1.0, 1.5, 2.0, 2.5, np.inf)


def run_mapping(folder: Path) -> dict:
    """The ``mapping`` section of the run's config as written (keys absent in runs older than them)."""
    tree = yaml.safe_load((folder / "config.yaml").read_text()) or {}
    return tree.get("mapping") or {}


def run_margin(mapping: dict) -> int:
    """The margin the run used: its config's, or 1 (the fixed margin before ``free_margin_cells``)."""
    return int(mapping.get("free_margin_cells", 1))


def run_seen_through(mapping: dict) -> bool:
    """Whether the run counted a peer's empty cells only where seen through (False before the key)."""
    return bool(mapping.get("free_seen_through", False))


def with_margin(r, margin: int, cell_m: float = MapConfig().height_cell_m,
                seen_through: bool = False) -> dict:
    """Robot result ``r``'s anchors with eq. 5's flags as a height map of ``margin`` cells (of ``cell_m``,
    the run's) gives them, its peers' empty cells ``seen_through`` or not (only flags the run set can
    stay), and :func:`dynamic_removal` of that map. A peer's grids are placed by its anchors in the point
    map, there with ``points.peer_columns``."""
    hm = GlobalHeightMap(cell_m, wall_margin_cells=margin, seen_through=seen_through)
    grids = {(r.name, k): g for k, g in r.loops.own_grids.items()}
    grids.update({(p, k): g for p, gs in r.loops.peer_grids.items() for k, g in gs.items()})
    for key, a in r.map.anchors.items():
        if key in grids and a.T_shared_kf is not None:
            hm.add(key, grids[key], a.T_shared_kf)
    raster = hm.raster()
    replayed = SimpleNamespace(anchors={})  # what dynamic_removal reads: anchors with their rules' flags
    for key, a in r.map.anchors.items():
        if key[0] == r.name and CROSS_ROBOT in a.reasons and raster is not None:
            b = type(a)(a.cm, a.T_shared_kf, a.labels, dict(a.reasons))
            b.reasons[CROSS_ROBOT] = a.reasons[CROSS_ROBOT] & cleared_by_others(
                raster, r.name, a.world, np.ones(len(a.cm), bool))
            a = b
        replayed.anchors[key] = a
    return dynamic_removal(replayed, r.name)


def wrongly_cleared(r, truth, world) -> dict:
    """Static points of ``r`` that eq. 5 alone removed, by nearest surface and by height over the true
    terrain (metres)."""
    from dslam.core.geometry import transform_points
    from dslam.sim.surfaces import Surface

    frame = dict(zip(r.keyframes.ids.tolist(), r.keyframes.frame_index.tolist()))
    pts = []
    for (robot, k), a in r.map.anchors.items():
        if robot != r.name or a.labels is None or CROSS_ROBOT not in a.reasons:
            continue
        motion = a.reasons.get(MOTION, np.zeros(len(a.cm), bool))
        m = (a.labels == PointLabel.STATIC) & a.reasons[CROSS_ROBOT] & ~motion
        if m.any():
            T_world_kf = truth.T_world_start @ truth.gt_poses[frame[k]]
            pts.append(transform_points(T_world_kf, a.points[m].astype(float)))
    if not pts:
        return {"points": 0, "surfaces": [], "heights": []}
    w = np.vstack(pts)
    _, kind = nearest_surfaces(w, world)
    names, counts = np.unique(kind, return_counts=True)
    h = w[:, 2] - world.road.ground_z(w[:, :2])
    return {"points": len(w),
            "surfaces": sorted(((Surface(n).name.lower(), int(c)) for n, c in zip(names, counts)),
                               key=lambda x: -x[1]),
            "heights": [(lo, hi, int(((h >= lo) & (h < hi)).sum())) for lo, hi in
                        zip(HEIGHT_BINS_M[:-1], HEIGHT_BINS_M[1:])]}


def _pct(v) -> str:
    return "n/a" if v is None else f"{100 * v:.2f} %"


def _shares(removed: dict) -> str:
    return " | ".join(_pct(removed[f"{c.name.lower()}_removed"]) for c in LABELS)


def table(rows: dict, wrong: dict, base: int, command: str, through: bool = False) -> str:
    """``rows[robot][(margin, seen through)]``: :func:`with_margin`'s figures."""
    lines = [f"# Eq. 5's margin around the observer's obstacles\n\n`{command}`\n",
             f"The run's own margin is {base} cells, and it counted its peers' empty cells "
             f"{'only where seen through' if through else 'whether seen through or not'}; the other rows are "
             "replayed from its grids and poses.\n",
             "| robot | margin [cells] | seen through | rule | " + " | ".join(c.name.lower() for c in LABELS)
             + " |", "|---|---|---|---|" + "---|" * len(LABELS)]
    for name, by_margin in rows.items():
        first = next(iter(by_margin.values()))
        lines.append(f"| {name} | | | frame to frame | {_shares(first['frame_to_frame'])} |")
        lines += [f"| {name} | {m} | {'yes' if t else 'no'} | with eq. 5 | {_shares(d['with_multi_robot'])} |"
                  for (m, t), d in by_margin.items()]
    for name, w in wrong.items():
        lines += [f"\nStatic points of {name} that eq. 5 alone removed (margin {base}): {w['points']}\n",
                  "| surface | points |", "|---|---|"]
        lines += [f"| {s} | {n} |" for s, n in w["surfaces"]]
        lines += ["\n| height over the terrain [m] | points |", "|---|---|"]
        lines += [f"| {lo:g} to {hi:g} | {n} |" for lo, hi, n in w["heights"]]
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, default=Path("results"))
    ap.add_argument("--margins", type=int, nargs="*", default=[3, 4], help="wider margins to replay")
    ap.add_argument("--out", type=Path, default=RESULTS)
    a = ap.parse_args(argv)
    run, mapping = read_run(a.run), run_mapping(a.run)
    base, through = run_margin(mapping), run_seen_through(mapping)
    if any(m < base for m in a.margins):
        raise SystemExit(f"--margins: the run used {base} cells; only wider margins can be replayed")
    robots = [r for r in run.robots.values() if r.map is not None and r.loops is not None]
    if not robots:
        raise SystemExit(f"{a.run}: no robot with a map and its grids")
    if not (mapping.get("points") or {}).get("peer_columns", True):
        raise SystemExit(f"{a.run}: ran with mapping.points.peer_columns false: its peers' grids have no "
                         "anchors to be placed by")
    cell_m = float(mapping.get("height_cell_m", MapConfig().height_cell_m))
    replays = [(m, through) for m in [base, *a.margins]] + ([] if through else [(base, True)])
    rows = {r.name: {(m, t): with_margin(r, m, cell_m, t) for m, t in replays} for r in robots}
    wrong = {}
    world = _world(a.run)
    if world is not None:
        wrong = {r.name: wrongly_cleared(r, run.truth[r.name], world) for r in robots if r.name in run.truth}
    publish(a.out, "eq5_margin", table(rows, wrong, base, command_line(), through))


def _world(folder: Path):
    """The simulated world of the run (None for real data)."""
    from dslam.config import load_config
    from dslam.datasets.registry import build_dataset

    ds = build_dataset(load_config(folder / "config.yaml").dataset)
    return getattr(ds, "world", None)


if __name__ == "__main__":
    main()
