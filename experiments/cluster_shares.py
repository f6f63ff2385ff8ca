"""The motion filter's votes, read off a curve: every setting of the two cluster shares, of the groups
of flagged points a static cluster leaves alone and of the nearest scans that count as seeing a place
occupied, with and without the low points that follow their neighbours, judged on the same evidence,
against the truth, whichever frames become keyframes.

    python experiments/cluster_shares.py [--config configs/kitti08_2robots.yaml] [--phases 0,1,2,3]
        [--run RUN]

Each robot's frames of the config are filtered with ground-truth poses (as
``experiments/dynamic_removal.py`` does, the points within the map's 50 m), once for each keyframe
phase: the keyframe selector started that many frames after the robot's first, so that the keyframes
fall on other frames, as they do when a run's odometry measures its metres a little differently. With
``--run`` (a finished run of the same config) each robot's frames are filtered again, at each phase, with
that run's odometry poses (``robots/<name>/trajectory.npz``), as the run's own motion filter had them:
phase 0 then makes the run's own keyframes, and the odometry's error joins the worst case. The
scans' free votes and their occupied votes by gap of every keyframe's tested points are kept
(:class:`~dslam.mapping.dynamic.Evidence`), then judged again (:func:`~dslam.mapping.dynamic.judge`)
under each setting of ``mapping.motion_filter.occupied_min_gap_frames``, ``cluster_dynamic_share``,
``cluster_static_share`` and ``cluster_keep_points`` (followers over ``follow_above_m``), and, at the
config's gap and groups kept, without followers. A setting's figure on a robot is its worst over the
phases (and poses): the most static points it removes and the fewest dynamic ones. Writes
``cluster_shares.md``: a table of those for each robot, the config's own setting marked, and each
condition's figures for the chosen setting. The first robot's frames choose the setting (the most dynamic
points removed with at most 1 % of the static ones, in every condition); the others' tell how well that
choice holds on frames it was not read from.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from common import command_line, publish  # noqa: E402
from dynamic_removal import decide, from_run, simulated, simulator_parser  # noqa: E402
from executors import PoolExecutor, tracked  # noqa: E402

from dslam.core.frame import PointLabel  # noqa: E402
from dslam.mapping.dynamic import Evidence, Geometry, judge  # noqa: E402

OCCUPIED_GAPS = (2, 4, 6, 8, 10)  # frames; 2 is min_gap_frames: every scan tested counts as occupied
DYNAMIC_SHARES = (0.4, 0.45, 0.5, 0.55, 0.6, 0.65)
STATIC_SHARES = (None, 0.15, 0.2, 0.25, 0.3, 0.35)
KEPT_GROUPS = (None, 20, 40, 80)  # points; a car's group of own flags that the static vote leaves alone
STATIC_BUDGET = 0.01  # the goal: at most 1 % of the static points removed


def record(ds, cfg, start: int, stop: int, phase: int = 0, poses: np.ndarray | None = None) -> list[
        tuple[np.ndarray, np.ndarray, np.ndarray, Evidence]]:
    """(cloud, labels, heights over the local ground, evidence) of each keyframe of frames [start, stop),
    the first no earlier than ``start + phase``; the followers are left to each setting (``heights``).
    ``poses`` (stop - start, 4, 4): the frames' poses (a run's odometry) instead of the ground truth."""
    evidence = {}
    decided, heights = decide(ds, cfg, start, stop, lambda kf, ev: evidence.__setitem__(kf.id, ev),
                              poses=poses, phase=phase)
    return [(k.cloud, k.labels, heights[k.id], evidence[k.id]) for k in decided]


class Judged:
    """Recorded keyframes (:func:`record`), judged under many settings: each keyframe's followers and
    :class:`~dslam.mapping.dynamic.Geometry` are found once for each height the followers start at. The
    tested points are the recording's, so a setting may differ from it in its votes, shares, occupied gap
    and followers only."""

    def __init__(self, keyframes: list):
        self.keyframes, self._found = keyframes, {}

    def _evidence(self, params) -> list[tuple[Evidence, Geometry]]:
        key = params.follow_above_m, params.cluster_m, params.follow_radius_m
        if key not in self._found:
            found = []
            for cloud, _, heights, ev in self.keyframes:
                ev = replace(ev, followers=_followers(ev, heights, params.follow_above_m))
                found.append((ev, Geometry.of(cloud, ev, params)))
            self._found[key] = found
        return self._found[key]

    def removed(self, params) -> tuple[float, float]:
        """(static, dynamic) shares of the keyframes' points that ``params`` removes."""
        static = dynamic = n_static = n_dynamic = 0
        for (cloud, labels, _, _), (ev, geometry) in zip(self.keyframes, self._evidence(params)):
            flags = judge(cloud, ev, params, geometry)
            s, d = labels == PointLabel.STATIC, labels == PointLabel.DYNAMIC
            static, dynamic = static + int(flags[s].sum()), dynamic + int(flags[d].sum())
            n_static, n_dynamic = n_static + int(s.sum()), n_dynamic + int(d.sum())
        return static / max(n_static, 1), dynamic / max(n_dynamic, 1)


def _followers(ev: Evidence, heights: np.ndarray, above_m: float | None) -> np.ndarray:
    """Indices of the untested points higher than ``above_m`` over the ground (None: none)."""
    if above_m is None or heights is None:  # no followers, or no ground known: every point tested
        return np.zeros(0, np.int64)
    untested = np.ones(len(heights), bool)
    untested[ev.tested] = False
    return np.flatnonzero(untested & (heights > above_m))


def settings(base) -> list:
    """Followers on at every occupied gap and size of the groups kept, and off at the config's gap and
    groups; each with every pair of shares."""
    follow = base.follow_above_m if base.follow_above_m is not None else 0.1
    grid = [(follow, k, g) for k in KEPT_GROUPS for g in OCCUPIED_GAPS] + [
        (None, base.cluster_keep_points, base.occupied_min_gap_frames)]
    return [base.model_copy(update=dict(follow_above_m=f, cluster_keep_points=k, occupied_min_gap_frames=g,
                                        cluster_dynamic_share=d, cluster_static_share=s))
            for f, k, g in grid for d in DYNAMIC_SHARES for s in STATIC_SHARES]


def worst(phases: list[tuple[float, float]]) -> tuple[float, float]:
    """(the most static, the fewest dynamic) of a setting's (static, dynamic) shares over the phases."""
    return max(s for s, _ in phases), min(d for _, d in phases)


def chosen(rows: list, robot: int) -> int:
    """The row that removes the most dynamic points of ``robot`` within the static budget, in the worst
    of its phases (of equals, the first); -1 if none keeps within it."""
    ok = [i for i, r in enumerate(rows) if worst(r[1][robot])[0] <= STATIC_BUDGET]
    return max(ok, key=lambda i: worst(rows[i][1][robot])[1]) if ok else -1


def _key(p) -> tuple:
    return (p.follow_above_m, p.cluster_keep_points, p.occupied_min_gap_frames, p.cluster_dynamic_share,
            p.cluster_static_share)


def _none(v) -> str:
    return "none" if v is None else f"{v:g}"


def _pct(shares: tuple[float, float]) -> str:
    return f"{100 * shares[0]:.2f} / {100 * shares[1]:.2f}"


def conditions(phases: list[int], run: Path | None = None) -> list[tuple[str, int]]:
    """(poses, phase) of each column of a setting's figures: ground truth at every phase, then, with a
    ``run``, its odometry at every phase."""
    return [(p, k) for p in ("truth", *(("odometry",) if run else ())) for k in phases]


def _label(condition: tuple[str, int]) -> str:
    poses, phase = condition
    return f"phase {phase}" if poses == "truth" else f"{poses}, phase {phase}"


def table(rows: list, names: list[str], base, command: str, phases: list[int],
          run: Path | None = None) -> str:
    """One table for each robot: a line for each (followers, occupied gap, dynamic share), a column for
    each static share, the worst over the :func:`conditions` (the phases, with ``run``'s odometry too); *
    the config's setting, ^ the one the first robot's frames choose. Then each condition's figures of the
    chosen setting and of the config's."""
    best = chosen(rows, 0)
    statics = list(STATIC_SHARES)
    poses = "ground-truth poses" + (f" and the odometry of the run `{run}`" if run else "")
    also = " and poses" if run else ""
    lines = [f"# The motion filter's votes on a curve\n\n`{command}`\n",
             f"Frame to frame (eq. 4) alone, {poses}, keyframe phases "
             f"{', '.join(map(str, phases))} (the keyframe selector started that many frames after the "
             f"robot's first). Static / dynamic points removed [%], the worst over the phases{also}: the "
             "most static and the fewest dynamic. The occupied gap: only scans at least that many frames "
             "from the keyframe count as seeing a place occupied. * the config's setting; ^ the most dynamic "
             f"points of {names[0]} within 1 % of its static ones in every phase{also}.\n"]
    for robot, name in enumerate(names):
        head = " | ".join(f"static {_none(v)}" for v in statics)
        lines += [f"## {name}\n", "| followers over [m] | groups kept [points] | occupied gap | dynamic "
                  f"share | {head} |", "|---|---|---|---|" + "---|" * len(statics)]
        cells: dict[tuple, dict] = {}
        for i, (p, shares) in enumerate(rows):
            mark = ("*" if _key(p) == _key(base) else "") + ("^" if i == best else "")
            cells.setdefault(_key(p)[:4], {})[p.cluster_static_share] = _pct(worst(shares[robot])) + mark
        for (follow, kept, gap, dynamic), line in cells.items():
            values = " | ".join(line.get(v, "") for v in statics)
            lines.append(f"| {_none(follow)} | {_none(kept)} | {gap} | {dynamic:g} | {values} |")
        lines.append("")
    config = [i for i, (p, _) in enumerate(rows) if _key(p) == _key(base)]
    picked = [("*^ chosen, the config's" if best in config else "^ chosen", best)] + [
        ("* config", i) for i in config if i != best]
    columns = [_label(c) for c in conditions(phases, run)]
    lines += ["## By phase\n", f"Static / dynamic points removed [%] in each phase{also}.\n",
              "| setting | followers, groups kept, gap, shares | robot | " + " | ".join(columns) + " |",
              "|---|---|---|" + "---|" * len(columns)]
    for what, i in picked:
        if i < 0:
            continue
        p, shares = rows[i]
        setting = (f"{_none(p.follow_above_m)}, {_none(p.cluster_keep_points)}, {p.occupied_min_gap_frames}, "
                   f"{p.cluster_dynamic_share:g} / {_none(p.cluster_static_share)}")
        lines += [f"| {what} | {setting} | {name} | " + " | ".join(_pct(x) for x in shares[robot]) + " |"
                  for robot, name in enumerate(names)]
    return "\n".join(lines) + "\n"


def _curve(job) -> list[tuple[float, float]]:
    """(static, dynamic) removed under each of :func:`settings` on one robot's frames at one phase, with
    ground-truth poses or (``trajectory``: a run's ``trajectory.npz`` of the robot) its odometry."""
    config, overrides, robot, phase, trajectory = job
    cfg, ds = simulated(SimpleNamespace(config=config, overrides=overrides), "cluster_shares.py")
    r = cfg.robots[robot]
    stop = min(r.stop or len(ds), len(ds))
    poses, _ = from_run(trajectory, "poses", r.start, stop)
    keyframes = record(ds, cfg, r.start, stop, phase, poses)
    if not keyframes:
        raise SystemExit(f"--phases {phase}: no keyframe on {r.name}'s frames from that phase")
    judged = Judged(keyframes)
    return [judged.removed(p) for p in settings(cfg.mapping.motion_filter)]


def main(argv=None) -> None:
    ap = simulator_parser(__doc__, "configs/kitti08_2robots.yaml")
    ap.add_argument("--phases", default="0,1,2,3", help="keyframe phases in frames, comma-separated")
    ap.add_argument("--workers", type=int, default=None, help="processes (default: one per job, the cores)")
    ap.add_argument("--run", type=Path, help="a finished run of the config: its robots' odometry poses too")
    a = ap.parse_args(argv)
    try:
        phases = [int(x) for x in a.phases.split(",")]
    except ValueError:
        phases = []
    if not phases or min(phases) < 0:
        raise SystemExit(f"--phases {a.phases}: give frames of 0 or more, comma-separated")
    cfg, _ = simulated(a, "cluster_shares.py")
    if a.run:
        _check_run(a.run, cfg)
    columns = conditions(phases, a.run)
    jobs = [(a.config, a.overrides, robot, k, _trajectory(a.run, r.name) if poses == "odometry" else None)
            for robot, r in enumerate(cfg.robots) for poses, k in columns]
    curves = list(tracked(PoolExecutor(a.workers).map(_curve, jobs), len(jobs), "robots x phases"))
    n = len(columns)
    by_robot = [curves[r * n:(r + 1) * n] for r in range(len(cfg.robots))]  # the jobs' order
    rows = [(p, [[curve[i] for curve in robot] for robot in by_robot])
            for i, p in enumerate(settings(cfg.mapping.motion_filter))]
    names = [r.name for r in cfg.robots]
    text = table(rows, names, cfg.mapping.motion_filter, command_line(), phases, a.run)
    publish(a.out, "cluster_shares", text)


def _check_run(run: Path, cfg) -> None:
    """Exits unless ``run`` is a run of the config's robots (names, frames; none reversed)."""
    from dslam.config import load_config
    from dslam.core.errors import ConfigError

    if any(r.reverse for r in cfg.robots):
        raise SystemExit(f"--run {run}: a reversed robot's odometry runs against its frames' order")
    try:
        ran = load_config(run / "config.yaml").robots
    except ConfigError as e:
        raise SystemExit(f"--run {run}: no readable config.yaml of a run ({e})") from None
    ran, ours = ([(r.name, r.start, r.stop, r.reverse) for r in robots] for robots in (ran, cfg.robots))
    if ran != ours:
        raise SystemExit(f"--run {run}: its robots {ran} are not the config's {ours}")


def _trajectory(run: Path, robot: str) -> Path:
    """The run's ``trajectory.npz`` of ``robot``; exits naming it if there is none."""
    path = run / "robots" / robot / "trajectory.npz"
    if not path.is_file():
        raise SystemExit(f"--run {run}: no {path.relative_to(run)} (not a finished run of this config?)")
    return path


if __name__ == "__main__":
    main()
