"""RING's coarse test against its full-resolution one, on the grids of a finished run: what the docs'
figures for ``loops.ring.coarse_gate_margin`` come from.

    python experiments/coarse_gate.py --run DIR [--robot r0]

Every own keyframe of the robot is queried against the first peer's submaps and every peer submap
against its keyframes (as the loop detector does, but with the whole databases), and each of the top-k
matches is posed on the coarse images. For each match: the aligned score of the coarse images and of the
full-resolution ones at the coarse pose, and (refined at full resolution) whether it then verifies. The
table gives the linear fit of the full-resolution score on the coarse one, the lowest coarse score of a
match the full-resolution test keeps and of one that verifies, the share the coarse test drops, and how
many queries choose another match with the coarse test than without it. Writes ``coarse_gate.md``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from common import RESULTS, command_line, publish  # noqa: E402

from dslam.loops.detector import LoopParams, best_match  # noqa: E402
from dslam.place.database import DescriptorDB  # noqa: E402
from dslam.place.ring import Ring, _poses  # noqa: E402
from dslam.results import read_run  # noqa: E402


def scores(ring: Ring, params: LoopParams, queries: list, db: DescriptorDB) -> np.ndarray:
    """(M, 3): coarse score, full-resolution score at the coarse pose, verified (0/1) of every match."""
    f, rows = ring.p.coarse_translation, []
    for q in queries:
        matches = db.query(q, params.top_k)
        targets = [db.descriptor(m.key) for m in matches]
        if not targets:
            continue
        coarse = _poses(q.coarse(f)[0], [t.coarse(f)[1] for t in targets], f * targets[0].cell_m,
                        [m.yaw for m in matches])
        for t, (xyyaw, _) in zip(targets, coarse):
            verified = ring.aligned_score(q, t, ring.refine_pose(q, t, xyyaw)) >= params.min_aligned
            rows.append((ring.coarse_aligned_score(q, t, xyyaw), ring.aligned_score(q, t, xyyaw),
                         float(verified)))
    return np.array(rows)


def chosen(params: LoopParams, queries: list, db: DescriptorDB) -> list:
    ring = Ring(params.ring)
    return [None if (b := best_match(ring, db, q, params)) is None else (b[0].key, tuple(np.round(b[1], 9)))
            for q in queries]


def table(rows: np.ndarray, params: LoopParams, same: int, n_queries: int, command: str) -> str:
    coarse, full, verified = rows[:, 0], rows[:, 1], rows[:, 2] > 0
    threshold = params.min_aligned - params.ring.coarse_slack
    gate = threshold + params.ring.coarse_gate_margin
    kept = full >= threshold
    slope, intercept = np.polyfit(coarse, full, 1)
    lines = [f"# RING's coarse test\n\n`{command}`\n",
             f"{len(rows)} matches of {n_queries} queries; full-resolution test {threshold:.2f}, coarse test "
             f"{gate:.2f}.\n", "| figure | value |", "|---|---|",
             f"| full-resolution score against the coarse one | {slope:.2f} x coarse {intercept:+.2f} |",
             f"| lowest coarse score the full-resolution test keeps | "
             f"{_lowest(coarse[kept])} |",
             f"| lowest coarse score of a verified match it keeps | "
             f"{_lowest(coarse[kept & verified])} |",
             f"| matches the coarse test drops | {100 * (coarse < gate).mean():.1f} % |",
             f"| kept by the full-resolution test, dropped by the coarse one | "
             f"{int((kept & (coarse < gate)).sum())} |",
             f"| queries choosing the same match with and without the coarse test | {same} of {n_queries} |"]
    return "\n".join(lines) + "\n"


def _lowest(v: np.ndarray) -> str:
    return f"{v.min():.3f}" if len(v) else "n/a"


def main(argv=None) -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, required=True, help="a finished run's folder (with loops)")
    ap.add_argument("--robot", default="r0")
    ap.add_argument("--out", type=Path, default=RESULTS)
    a = ap.parse_args(argv)
    robot = read_run(a.run).robots.get(a.robot)
    if robot is None or robot.loops is None or not robot.loops.peer_grids:
        raise SystemExit(f"{a.run}: no loop grids of robot {a.robot!r} with a peer")
    params = LoopParams()
    ring = Ring(params.ring)
    own = [ring.describe(g) for g in robot.loops.own_grids.values()]
    peer = [ring.describe(g) for g in next(iter(robot.loops.peer_grids.values())).values()]
    own_db, peer_db = DescriptorDB(ring), DescriptorDB(ring)
    for k, d in enumerate(own):
        own_db.add(k, d)
    for k, d in enumerate(peer):
        peer_db.add(k, d)
    rows = np.vstack([scores(ring, params, peer, own_db), scores(ring, params, own, peer_db)])
    plain = params.model_copy(update={"ring": params.ring.model_copy(update={"coarse_gate_margin": None})})
    with_test = chosen(params, peer, own_db) + chosen(params, own, peer_db)
    without = chosen(plain, peer, own_db) + chosen(plain, own, peer_db)
    same = sum(a_ == b_ for a_, b_ in zip(with_test, without))
    publish(a.out, "coarse_gate", table(rows, params, same, len(with_test), command_line()))


if __name__ == "__main__":
    main()
