"""The motion filter's votes, read off a curve: every setting of the two cluster shares and of the
nearest scans that count as seeing a place occupied, with and without the low points that follow their
neighbours, judged on the same evidence, against the truth.

    python experiments/cluster_shares.py [--config configs/kitti08_2robots.yaml]

Each robot's frames of the config are filtered once with ground-truth poses (as
``experiments/dynamic_removal.py`` does, the points within the map's 50 m): the scans' free votes and
their occupied votes by gap of every keyframe's tested points are kept
(:class:`~dslam.mapping.dynamic.Evidence`), then judged again (:func:`~dslam.mapping.dynamic.judge`)
under each setting of ``mapping.motion_filter.occupied_min_gap_frames``, ``cluster_dynamic_share`` and
``cluster_static_share`` (followers over ``follow_above_m``), and, at the config's gap, without
followers. Writes ``cluster_shares.md``: the static and dynamic points removed, a table for each robot,
the config's own setting marked. The first robot's frames choose the setting (the most dynamic points
removed with at most 1 % of the static ones); the others' tell how well that choice holds on frames it
was not read from.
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

OCCUPIED_GAPS = (2, 4, 6, 8, 10)  # frames; 2 is min_gap_frames: every scan tested counts as occupied
DYNAMIC_SHARES = (0.4, 0.45, 0.5, 0.55, 0.6, 0.65)
STATIC_SHARES = (None, 0.15, 0.2, 0.25, 0.3, 0.35)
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
    """Followers on at every occupied gap, and off at the config's; each with every pair of shares."""
    follow = base.follow_above_m if base.follow_above_m is not None else 0.1
    grid = [(follow, g) for g in OCCUPIED_GAPS] + [(None, base.occupied_min_gap_frames)]
    return [base.model_copy(update=dict(follow_above_m=f, occupied_min_gap_frames=g, cluster_dynamic_share=d,
                                        cluster_static_share=s))
            for f, g in grid for d in DYNAMIC_SHARES for s in STATIC_SHARES]


def chosen(rows: list, robot: int) -> int:
    """The row that removes the most dynamic points of ``robot`` within the static budget."""
    ok = [i for i, r in enumerate(rows) if r[1][robot][0] <= STATIC_BUDGET]
    return max(ok, key=lambda i: rows[i][1][robot][1]) if ok else -1


def _key(p) -> tuple:
    return p.follow_above_m, p.occupied_min_gap_frames, p.cluster_dynamic_share, p.cluster_static_share


def table(rows: list, names: list[str], base, command: str) -> str:
    """One table for each robot: a line for each (followers, occupied gap, dynamic share), a column for
    each static share; * the config's setting, ^ the one the first robot's frames choose."""
    best = chosen(rows, 0)
    statics = list(STATIC_SHARES)
    lines = [f"# The motion filter's votes on a curve\n\n`{command}`\n",
             "Frame to frame (eq. 4) alone, ground-truth poses; static / dynamic points removed [%]. The "
             "occupied gap: only scans at least that many frames from the keyframe count as seeing a place "
             f"occupied. * the config's setting; ^ the most dynamic points of {names[0]} within 1 % of its "
             "static ones.\n"]
    for robot, name in enumerate(names):
        head = " | ".join(f"static {'none' if v is None else f'{v:g}'}" for v in statics)
        lines += [f"## {name}\n", f"| followers over [m] | occupied gap | dynamic share | {head} |",
                  "|---|---|---|" + "---|" * len(statics)]
        cells: dict[tuple, dict] = {}
        for i, (p, shares) in enumerate(rows):
            mark = ("*" if _key(p) == _key(base) else "") + ("^" if i == best else "")
            s, d = shares[robot]
            cells.setdefault(_key(p)[:3], {})[p.cluster_static_share] = f"{100 * s:.2f} / {100 * d:.2f}{mark}"
        for (follow, gap, dynamic), line in cells.items():
            values = " | ".join(line.get(v, "") for v in statics)
            lines.append(f"| {'none' if follow is None else follow} | {gap} | {dynamic:g} | {values} |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None) -> None:
    a = simulator_parser(__doc__, "configs/kitti08_2robots.yaml").parse_args(argv)
    cfg, ds = simulated(a, "cluster_shares.py")
    base = cfg.mapping.motion_filter
    robots = [(r.name, r.start, min(r.stop or len(ds), len(ds))) for r in cfg.robots]
    recorded = [record(ds, cfg, start, stop) for _, start, stop in robots]
    from rich.progress import track

    rows = [(p, [removed(k, p) for k in recorded]) for p in track(settings(base), description="settings")]
    publish(a.out, "cluster_shares", table(rows, [n for n, _, _ in robots], base, command_line()))


if __name__ == "__main__":
    main()
