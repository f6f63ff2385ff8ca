"""Teams of N robots on one procedural city (no data needed): what each robot pays as the team grows.

    python experiments/scaling.py [--sizes 1,2,4,8] [--workers 2]

N = 1 drives the whole procedural route alone; N = 2 is ``configs/procedural_2robots.yaml``; N = 4 and 8
are ``configs/procedural_4robots.yaml`` and ``configs/procedural_8robots.yaml`` (each robot shares a
stretch of street with the next, so the far robots join the shared frame only through a chain). Per team
size, over its robots: compute per scan (the robot's own stages, scan simulation excluded), bytes sent
and received per robot and per km driven, descriptor database size (own keyframes and received
submaps, entries and MB) and the median query time, the back end's step p99, joint ATE, and the robot
time until each robot joins the shared frame. Writes ``scaling.md`` and ``scaling.png``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from common import ROOT, Condition, command_line, executor, extra, fmt, parser, publish, run_conditions  # noqa: E402

CONFIGS = {1: "procedural_2robots.yaml", 2: "procedural_2robots.yaml", 4: "procedural_4robots.yaml",
           8: "procedural_8robots.yaml"}
ALONE = ["robots=[{name: r0, start: 0, stop: 2307}]"]  # N = 1: the whole route


def conditions(sizes: list[int], extra: list[str]) -> list[Condition]:
    unknown = sorted(set(sizes) - set(CONFIGS))
    if unknown:
        raise SystemExit(f"--sizes: no team of {unknown}; known: {', '.join(map(str, CONFIGS))}")
    return [Condition(f"n{n}", ROOT / "configs" / CONFIGS[n], (ALONE if n == 1 else []) + extra)
            for n in sizes]


def descriptor_bytes() -> int:
    """Bytes one RING entry holds in a robot's descriptor database (what a query correlates against)."""
    from dslam.grids.synthetic import box_scene, grid_seen_from
    from dslam.place.ring import Ring, RingParams

    ring = Ring(RingParams())
    return int(ring.stack_vector(ring.describe(grid_seen_from(box_scene(0), np.eye(4)))).nbytes)


def per_robot(s: dict, entry_bytes: int) -> dict[str, dict]:
    """Each robot's figures from a run's ``summary.json``."""
    out = {}
    by_robot = s.get("bandwidth", {}).get("by_robot", {})
    steps = s.get("timing", {}).get("backend_step_ms", {})
    for name, r in s["robots"].items():
        b, km = by_robot.get(name, {}), r.get("length_m", 0.0) / 1000
        entries = r["keyframes"] + sum(r.get("submaps_received", {}).values())
        out[name] = {
            # CPU seconds where the run kept them (they do not grow with the machine's load), else wall
            "compute_ms_per_scan": 1000 * (r["timing"].get("compute_cpu_s") or r["timing"]["compute_s"])
            / max(r["frames"], 1),
            "wall_ms_per_scan": 1000 * r["timing"]["compute_s"] / max(r["frames"], 1),
            "sent_bytes": b.get("sent_bytes", 0), "received_bytes": b.get("received_bytes", 0),
            "sent_kb_per_km": b.get("sent_bytes", 0) / 1000 / km if km else None,
            "received_kb_per_km": b.get("received_bytes", 0) / 1000 / km if km else None,
            "db_entries": entries, "db_mb": entries * entry_bytes / 1e6,
            "step_p99_ms": steps.get(name, {}).get("p99"),
            "ate_joint_m": r.get("ate_joint_rmse_m"),
            "joined_at_s": r.get("joined_shared_frame_at_s"), "in_shared_frame": r.get("in_shared_frame"),
        }
    return out


def _mean(rows: list[dict], key: str) -> float | None:
    v = [r[key] for r in rows if r.get(key) is not None]
    return float(np.mean(v)) if v else None


def _max(rows: list[dict], key: str) -> float | None:
    v = [r[key] for r in rows if r.get(key) is not None]
    return float(np.max(v)) if v else None


def table(summaries: dict, sizes: list[int], entry_bytes: int, command: str) -> str:
    rows = [f"# Scaling: teams of N robots on one procedural city\n\n`{command}`\n",
            "| N | CPU per scan, mean [ms] | x N=2 | wall per scan, mean [ms] "
            "| sent / received per robot [MB] | sent / received per km [kB] "
            "| descriptor DB per robot, max [entries / MB] | query median [ms] "
            "| back-end step p99, max [ms] | ATE joint, mean [m] | robots joined | joined by, latest [s] |",
            "|" + "---|" * 12]
    base = None
    if "n2" in summaries:
        base = _mean(list(per_robot(summaries["n2"], entry_bytes).values()), "compute_ms_per_scan")
    for n in sizes:
        s = summaries.get(f"n{n}")
        if s is None:
            continue
        r = list(per_robot(s, entry_bytes).values())
        c = _mean(r, "compute_ms_per_scan")
        joined = sum(1 for x in r if x["in_shared_frame"])
        rows.append(
            f"| {n} | {fmt(c, 1)} | {fmt(c / base if base and c else None)} "
            f"| {fmt(_mean(r, 'wall_ms_per_scan'), 1)} "
            f"| {fmt(_mean(r, 'sent_bytes') / 1e6)} / {fmt(_mean(r, 'received_bytes') / 1e6)} "
            f"| {fmt(_mean(r, 'sent_kb_per_km'), 0)} / {fmt(_mean(r, 'received_kb_per_km'), 0)} "
            f"| {fmt(_max(r, 'db_entries'), 0)} / {fmt(_max(r, 'db_mb'))} "
            f"| {fmt(s.get('loops', {}).get('timing', {}).get('query_ms_median'))} "
            f"| {fmt(_max(r, 'step_p99_ms'))} | {fmt(_mean(r, 'ate_joint_m'))} | {joined} of {len(r)} "
            f"| {fmt(_max(r, 'joined_at_s'), 1)} |")
    rows.append("\nCompute per scan is each robot's own stages (odometry, keyframes and grids, loops, "
                "back end, map, encoding) over its frames, the scan simulation excluded: CPU seconds (every "
                "thread of the process), which other processes on the cores do not inflate, and beside "
                "them the wall seconds, which they do. One RING entry holds "
                f"{entry_bytes:,} bytes. All robots of a team run in one process on this machine, one after "
                "another in time order, so compute is measured per robot, not as the team's wall time.")
    return "\n".join(rows) + "\n\n![](scaling.png)\n"


def plot(summaries: dict, sizes: list[int], entry_bytes: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ns = [n for n in sizes if f"n{n}" in summaries]
    rows = {n: list(per_robot(summaries[f"n{n}"], entry_bytes).values()) for n in ns}
    panels = [("CPU per scan [ms]", "compute_ms_per_scan"), ("received per robot [MB]", "received_bytes"),
              ("descriptor DB per robot [entries]", "db_entries"), ("joined the shared frame at [s]",
                                                                   "joined_at_s")]
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.2))
    for ax, (label, key) in zip(axes, panels):
        for n in ns:
            v = [r[key] / (1e6 if key == "received_bytes" else 1) for r in rows[n] if r[key] is not None]
            ax.scatter([n] * len(v), v, s=14, alpha=0.7)
        ax.plot(ns, [_mean(rows[n], key) / (1e6 if key == "received_bytes" else 1) if _mean(rows[n], key)
                     is not None else np.nan for n in ns], "k-", lw=1)
        ax.set(xlabel="robots in the team", title=label, xticks=ns)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> None:
    ap = parser(__doc__, "scaling")
    ap.add_argument("--sizes", default="1,2,4,8")
    ap.add_argument("--cached", action="store_true", help="the table of the finished runs only, run nothing")
    a = ap.parse_args(argv)
    sizes = [int(n) for n in a.sizes.split(",")]
    summaries = run_conditions(conditions(sizes, extra(a)), a.runs, executor(a), cached_only=a.cached)
    entry_bytes = descriptor_bytes()
    publish(a.out, "scaling", table(summaries, sizes, entry_bytes, command_line()))
    plot(summaries, sizes, entry_bytes, a.out / "scaling.png")


if __name__ == "__main__":
    main()
