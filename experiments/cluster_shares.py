"""The motion filter's cluster vote, read off a curve: every setting of the two cluster shares, with and
without the low points that follow their neighbours, judged on the same evidence, against the truth.

    python experiments/cluster_shares.py [--config configs/kitti08_2robots.yaml]

Each robot's frames of the config are filtered once with ground-truth poses (as
``experiments/dynamic_removal.py`` does, the points within the map's 50 m): the scans' free and occupied
votes of every keyframe's tested points are kept (:class:`~dslam.mapping.dynamic.Evidence`), then
judged again (:func:`~dslam.mapping.dynamic.judge`) under each setting of
``mapping.motion_filter.cluster_dynamic_share``, ``cluster_static_share`` and ``follow_above_m``.
Writes ``cluster_shares.md``: the static and dynamic points removed for each robot, the config's own
setting marked. The first robot's frames choose the setting (the most dynamic points removed with at
most 1 % of the static ones); the others' tell how well that choice holds on frames it was not read from.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from common import command_line, publish  # noqa: E402
from dynamic_removal import decide, simulated, simulator_parser  # noqa: E402

from dslam.core.frame import PointLabel  # noqa: E402
from dslam.mapping.dynamic import Evidence, judge, split_by_height  # noqa: E402

DYNAMIC_SHARES = (0.5, 0.45, 0.4, 0.35)
STATIC_SHARES = (None, 0.15, 0.2, 0.25, 0.3)
STATIC_BUDGET = 0.01  # the goal: at most 1 % of the static points removed


def record(ds, cfg, start: int, stop: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, Evidence]]:
    """(cloud, labels, heights over the local ground, evidence) of each keyframe of frames [start, stop),
    the followers left to each setting (``heights``)."""
    evidence = {}
    decided, heights = decide(ds, cfg, start, stop, lambda kf, ev: evidence.__setitem__(kf.id, ev))
    return [(k.cloud, k.labels, heights[k.id], evidence[k.id]) for k in decided]


def removed(keyframes: list, params) -> tuple[float, float]:
    """(static, dynamic) shares of the keyframes' points that ``params`` removes."""
    static = dynamic = n_static = n_dynamic = 0
    for cloud, labels, heights, ev in keyframes:
        followers = np.flatnonzero(split_by_height(heights, len(cloud), params)[1])
        flags = judge(cloud, replace(ev, followers=followers), params)
        s, d = labels == PointLabel.STATIC, labels == PointLabel.DYNAMIC
        static, dynamic = static + int(flags[s].sum()), dynamic + int(flags[d].sum())
        n_static, n_dynamic = n_static + int(s.sum()), n_dynamic + int(d.sum())
    return static / max(n_static, 1), dynamic / max(n_dynamic, 1)


def settings(base) -> list:
    follow = (None, base.follow_above_m if base.follow_above_m is not None else 0.1)
    return [base.model_copy(update=dict(follow_above_m=f, cluster_dynamic_share=d, cluster_static_share=s))
            for f in follow for d in DYNAMIC_SHARES for s in STATIC_SHARES]


def chosen(rows: list, robot: int) -> int:
    """The row that removes the most dynamic points of ``robot`` within the static budget."""
    ok = [i for i, r in enumerate(rows) if r[1][robot][0] <= STATIC_BUDGET]
    return max(ok, key=lambda i: rows[i][1][robot][1]) if ok else -1


def table(rows: list, names: list[str], base, command: str) -> str:
    best = chosen(rows, 0)
    lines = [f"# The motion filter's cluster vote on a curve\n\n`{command}`\n",
             "Frame to frame (eq. 4) alone, ground-truth poses; static / dynamic points removed. * the "
             f"config's setting; ^ the most dynamic points of {names[0]} within 1 % of its static ones.\n",
             "| followers over [m] | dynamic share | static share | " + " | ".join(names) + " |",
             "|---|---|---|" + "---|" * len(names)]
    for i, (p, shares) in enumerate(rows):
        mark = ("*" if (p.follow_above_m, p.cluster_dynamic_share, p.cluster_static_share) ==
                (base.follow_above_m, base.cluster_dynamic_share, base.cluster_static_share) else "")
        mark += "^" if i == best else ""
        cells = " | ".join(f"{100 * s:.2f} / {100 * d:.2f} %" for s, d in shares)
        follow, static = (v if v is not None else "none" for v in (p.follow_above_m, p.cluster_static_share))
        lines.append(f"| {follow} | {p.cluster_dynamic_share:g} | {static}{mark} | {cells} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    a = simulator_parser(__doc__, "configs/kitti08_2robots.yaml").parse_args(argv)
    cfg, ds = simulated(a, "cluster_shares.py")
    base = cfg.mapping.motion_filter
    robots = [(r.name, r.start, min(r.stop or len(ds), len(ds))) for r in cfg.robots]
    recorded = [record(ds, cfg, start, stop) for _, start, stop in robots]
    rows = [(p, [removed(k, p) for k in recorded]) for p in settings(base)]
    publish(a.out, "cluster_shares", table(rows, [n for n, _, _ in robots], base, command_line()))


if __name__ == "__main__":
    main()
