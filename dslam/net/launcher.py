"""``dslam team CONFIG``: every robot of a config as its own process on this machine, over Zenoh on
loopback, and one summary of the team at the end.

Robot k listens on ``tcp/127.0.0.1:<base_port + k>`` and connects to the robots before it, so the team
is a full mesh with no router. Each robot writes ``<out>/<robot>/``; the launcher adds ``summary.json``
and ``summary.md`` with every robot's figures and the joint ATE of the robots in the shared frame.
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from dslam.config import load_config
from dslam.eval.joint import joint_rmse
from dslam.eval.summary import fmt, write_summary

log = logging.getLogger(__name__)


def endpoints(k: int, base_port: int) -> tuple[list[str], list[str]]:
    return [f"tcp/127.0.0.1:{base_port + k}"], [f"tcp/127.0.0.1:{base_port + j}" for j in range(k)]


def robot_command(config: Path, name: str, out: Path, overrides: list[str], k: int, base_port: int) -> list[str]:
    listen, connect = endpoints(k, base_port)
    args = [sys.executable, "-m", "dslam.cli.main", "robot", str(config), "--name", name, "--out", str(out)]
    for o in overrides + [f"comm.zenoh.listen={json.dumps(listen)}", f"comm.zenoh.connect={json.dumps(connect)}"]:
        args += ["--set", o]
    return args


def run_team(config: Path, out: Path, overrides: list[str] | None = None) -> dict:
    overrides = list(overrides or [])
    cfg = load_config(config, overrides)
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    procs = {}
    for k, r in enumerate(cfg.robots):
        log_file = open(out / f"{r.name}.log", "w")
        cmd = robot_command(config, r.name, out / r.name, overrides, k, cfg.comm.net.base_port)
        procs[r.name] = (subprocess.Popen(cmd, stdout=log_file, stderr=subprocess.STDOUT, env=env), log_file)
    t0 = time.monotonic()
    codes = {}
    for name, (p, f) in procs.items():
        try:
            codes[name] = p.wait(timeout=max(1.0, cfg.comm.net.timeout_s - (time.monotonic() - t0)))
        except subprocess.TimeoutExpired:
            p.kill()
            codes[name] = "killed (timeout)"
        f.close()
    return collect(out, [r.name for r in cfg.robots], codes, time.monotonic() - t0)


def collect(out: Path, names: list[str], codes: dict, wall_s: float) -> dict:
    summary = {"robots": {}, "exit_codes": codes, "wall_s": wall_s}
    tracks, gts = {}, {}
    for name in names:
        f = out / name / "summary.json"
        summary["robots"][name] = json.loads(f.read_text()) if f.exists() else {"error": f"no summary (see {name}.log)"}
        if (out / name / "shared.npy").exists() and (out / name / "gt_shared.npy").exists():
            tracks[name], gts[name] = np.load(out / name / "shared.npy"), np.load(out / name / "gt_shared.npy")
    if tracks:
        for name, v in joint_rmse(tracks, gts).items():
            summary["robots"][name]["ate_joint_rmse_m"] = v
    write_summary(out / "summary.json", summary)
    (out / "summary.md").write_text(team_table(summary))
    return summary


def team_table(summary: dict) -> str:
    rows = ["| robot | exit | frames | keyframes | submaps received | loops in graph | ATE own [m] | ATE joint [m] "
            "| latency median [ms] | bytes on the wire | resent | CPU share | dropped: bad signature / duplicate / malformed |",
            "|" + "---|" * 13]
    for name, r in summary["robots"].items():
        if "error" in r:
            rows.append(f"| {name} | {summary['exit_codes'].get(name)} | {r['error']} |" + " |" * 10)
            continue
        b = r.get("bus", {})
        rows.append(f"| {name} | {summary['exit_codes'].get(name)} | {r['frames']} | {r['keyframes']} | "
                    f"{r['submaps_received_total']} | {r['loops_in_backend']} | {fmt(r.get('ate_rmse_m'))} | "
                    f"{fmt(r.get('ate_joint_rmse_m'))} | {fmt(r['latency_ms']['median'], 1)} | {b.get('wire_bytes', 0)} | "
                    f"{b.get('resent', 0)} | "
                    f"{fmt(r['cpu_share'], 2)} | {b.get('BadSignature', 0)} / {b.get('duplicate', 0)} / "
                    f"{b.get('Malformed', 0)} |")
    return "\n".join(rows) + f"\n\nWall time of the team: {summary['wall_s']:.1f} s.\n"
