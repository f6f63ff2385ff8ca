"""Per-scan odometry latency of networked robots (``dslam team``, Zenoh on loopback, frames at their
timestamps) whose back half runs in a worker thread, against the same robots with it inline and against
KISS-ICP alone (loops, back end and map off; it still picks keyframes, builds their submaps and publishes
them, inline), side by side in one run, alternating.

    dslam sim export configs/kitti08_quick.yaml --out DATA --frames 0:1900   # the scans, once
    python experiments/bench_latency.py [--data DATA] [--config configs/kitti08_quick.yaml] [--speed 0.33]
                                        [--reps 2]

``pose`` is a scan's latency from its due time (its timestamp, divided by ``--speed``) to its pose: how
long the reader was behind (``late``: what an inline back half holds it up by), plus reading the scan
(``read``) and KISS-ICP's call.
The robots read their scans as from a sensor driver, from a KITTI folder: ``--data``, or the config's
simulated scans exported into a temporary folder first (a robot rendering its own scans in its process
spent about as long on that as on its odometry, which made every condition late). Each robot runs on a
core of its own (``comm.net.pin_cpus``), as on a robot with a computer of its own: two robots unpinned on
two cores ran KISS-ICP's thread pools against each other, and KISS-ICP alone fell seconds behind its scans.
Medians over the repetitions of each robot's p50 / p99 in milliseconds, and the ratio of ``pose`` p99 to
KISS-ICP alone. Writes ``bench_latency.md`` and ``bench_latency.json``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from common import RESULTS, ROOT, command_line, fmt, publish  # noqa: E402

from dslam.config import load_config  # noqa: E402
from dslam.net.launcher import run_team  # noqa: E402

CONDITIONS = {
    "KISS-ICP alone": ["loops.enabled=false", "backend.enabled=false", "mapping.enabled=false",
                       "comm.net.back_half=inline"],
    "robot, back half inline": ["comm.net.back_half=inline"],
    "robot, back half in a thread": ["comm.net.back_half=thread"],  # niced (comm.net.back_half_nice)
    "robot, back half in a thread at the odometry's priority": ["comm.net.back_half=thread",
                                                                "comm.net.back_half_nice=0"],
}
PARTS = ("late", "read", "odometry", "pose", "queue", "back_half", "total")


def run_once(config: Path, speed: float, overrides: list[str], out: Path, data: Path) -> dict:
    """{robot: its net entry (scan_latency_ms, back_half_waits) and loops} of one team run."""
    source = ["dataset.kind=kitti", f"dataset.kitti.root={Path(data).resolve()}"]
    s = run_team(config, out, [f"comm.net.speed={speed}", "comm.net.pace=realtime", "eval.plot=false",
                               "comm.net.pin_cpus=true", *source, *overrides])
    bad = {r: c for r, c in s["exit_codes"].items() if c != 0}
    if bad:
        raise RuntimeError(f"robots failed: {bad}; see {out}/*.log")
    return {r: {"latency": v["net"]["scan_latency_ms"], "waits": v["net"].get("back_half_waits", 0),
                "mode": v["net"].get("back_half"),
                "loops": v.get("loops_in_backend", 0), "ate_joint": v.get("ate_joint_rmse_m")}
            for r, v in s["robots"].items()}


def export_scans(config: Path, out: Path) -> Path:
    """The config's simulated scans, frames 0 to its last robot's stop, as a KITTI folder under ``out``."""
    stop = max(r.stop for r in load_config(config).robots)
    subprocess.run([sys.executable, "-m", "dslam.cli.main", "sim", "export", str(config), "--out", str(out),
                    "--frames", f"0:{stop}"], check=True, stdout=subprocess.DEVNULL)
    return out


def measure(config: Path, speed: float, reps: int, data: Path | None = None) -> dict:
    """Every condition ``reps`` times, alternating; without ``data`` the scans are exported first."""
    runs: dict[str, list[dict]] = {c: [] for c in CONDITIONS}
    with tempfile.TemporaryDirectory() as tmp:
        data = data if data is not None else export_scans(config, Path(tmp) / "scans")
        for k in range(reps):
            for j, (label, overrides) in enumerate(CONDITIONS.items()):
                runs[label].append(run_once(config, speed, overrides, Path(tmp) / f"{k}_{j}", data))
    return runs


def _median(runs: list[dict], robot: str, part: str, stat: str) -> float | None:
    v = [r[robot]["latency"][part][stat] for r in runs if r[robot]["latency"].get(part)]
    return float(np.median(v)) if v else None


def table(runs: dict, command: str, speed: float, reps: int) -> str:
    robots = list(next(iter(runs.values()))[0])
    alone = runs["KISS-ICP alone"]
    rows = [f"# Per-scan odometry latency of networked robots\n\n`{command}`\n",
            f"Frames at their timestamps / {speed:g}; {reps} runs of each condition, alternating; medians of "
            "the runs' figures, milliseconds. `pose`: scan due to pose out (`late` + `read` + `odometry`).\n",
            "| condition | robot | late p99 | read p50 | odometry p50 | odometry p99 | pose p50 | pose p99 "
            "| pose p99 / KISS-ICP alone | queue p99 | back half p50 | back half p99 | total p99 | waits "
            "| loops |",
            "|" + "---|" * 15]
    for label, rs in runs.items():
        for r in robots:
            m = {(p, s): _median(rs, r, p, s) for p in PARTS for s in ("median", "p99")}
            base = _median(alone, r, "pose", "p99")
            ratio = m[("pose", "p99")] / base if base and m[("pose", "p99")] is not None else None
            cells = [fmt(m[k], 1) for k in (("late", "p99"), ("read", "median"), ("odometry", "median"),
                                            ("odometry", "p99"), ("pose", "median"), ("pose", "p99"))]
            cells += [fmt(ratio)] + [fmt(m[k], 1) for k in (("queue", "p99"), ("back_half", "median"),
                                                             ("back_half", "p99"), ("total", "p99"))]
            cells += [str(int(np.median([x[r][k] for x in rs]))) for k in ("waits", "loops")]
            rows.append(f"| {label} | {r} | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "kitti08_quick.yaml")
    ap.add_argument("--speed", type=float, default=0.33,
                    help="data seconds per wall second (0.33: KISS-ICP on one core of this machine keeps "
                         "up, at 100 ms a scan median, 300 ms p99)")
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--data", type=Path, help="a KITTI folder of the scans (dslam sim export), read as from "
                                             "a driver; default: the config's scans, exported first")
    ap.add_argument("--out", type=Path, default=RESULTS)
    a = ap.parse_args(argv)
    runs = measure(a.config, a.speed, a.reps, a.data)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "bench_latency.json").write_text(json.dumps(runs, indent=1))
    publish(a.out, "bench_latency", table(runs, command_line(), a.speed, a.reps))


if __name__ == "__main__":
    main()
