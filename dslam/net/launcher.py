"""``dslam team CONFIG``: every robot of a config as its own process on this machine, over Zenoh on
loopback, and one summary of the team at the end.

Robot k listens on ``tcp/127.0.0.1:<base_port + k>`` and connects to the robots before it, so the team
is a full mesh with no router. Each robot writes its results folder ``<out>/<robot>/``; the launcher
evaluates them together, as an in-process run is evaluated, into ``<out>/summary.json`` and ``summary.md``.
"""

from __future__ import annotations

import json
import logging
import os
import secrets
import subprocess
import sys
import time
from pathlib import Path

from dslam.config import load_config
from dslam.core.errors import ConfigError, DataError
from dslam.eval.evaluate import evaluate
from dslam.eval.summary import network_table, robots_table, write_summary
from dslam.results import read_run

log = logging.getLogger(__name__)


def endpoints(k: int, base_port: int) -> tuple[list[str], list[str]]:
    return [f"tcp/127.0.0.1:{base_port + k}"], [f"tcp/127.0.0.1:{base_port + j}" for j in range(k)]


def robot_command(config: Path, name: str, out: Path, overrides: list[str], k: int,
                  base_port: int) -> list[str]:
    listen, connect = endpoints(k, base_port)
    args = [sys.executable, "-m", "dslam.cli.main", "robot", str(config), "--name", name, "--out", str(out)]
    for o in overrides + [f"comm.zenoh.listen={json.dumps(listen)}",
                          f"comm.zenoh.connect={json.dumps(connect)}"]:
        args += ["--set", o]
    return args


def _pinned(k: int):
    """For the k-th robot's process, before it starts: run on one core of this machine's, k modulo their
    number (Linux), as if each robot had a computer of its own. Set in the child before it runs anything
    (``preexec_fn``), so every thread it starts inherits the core; the launcher starts no threads of its
    own before, which ``preexec_fn`` needs."""
    if not hasattr(os, "sched_setaffinity"):
        raise ConfigError("comm.net.pin_cpus needs Linux (os.sched_setaffinity)")
    cpus = sorted(os.sched_getaffinity(0))
    return lambda: os.sched_setaffinity(0, {cpus[k % len(cpus)]})


def team_environment(auth, env: dict, overrides: list[str]) -> dict:
    """The robot processes' environment: ``env``, with a team key made for this team when neither the
    config (``comm.auth``) nor the environment holds one. On one machine the robots are the launcher's
    children, so a key handed to them is enough; robots on separate machines still need one they share.
    May add an override to ``overrides`` (the variable's name, when the config names none)."""
    if auth.key or env.get(auth.key_env or ""):
        return env
    name = auth.key_env or "DSLAM_TEAM_KEY"
    if not auth.key_env:
        overrides.append(f"comm.auth.key_env={name}")
    log.warning("no team key set (comm.auth.key or $%s): made one for this team's processes; robots on "
                "separate machines need a key they share", name)
    return {**env, name: secrets.token_hex(16)}


def run_team(config: Path, out: Path, overrides: list[str] | None = None) -> dict:
    overrides = list(overrides or [])
    cfg = load_config(config, overrides)
    out.mkdir(parents=True, exist_ok=True)
    env = team_environment(cfg.comm.auth, dict(os.environ, OPENBLAS_NUM_THREADS="1"), overrides)
    procs = {}
    for k, r in enumerate(cfg.robots):
        log_file = open(out / f"{r.name}.log", "w")
        cmd = robot_command(config, r.name, out / r.name, overrides, k, cfg.comm.net.base_port)
        procs[r.name] = (subprocess.Popen(cmd, stdout=log_file, stderr=subprocess.STDOUT, env=env,
                                          preexec_fn=_pinned(k) if cfg.comm.net.pin_cpus else None), log_file)
    t0 = time.monotonic()
    codes = {}
    for name, (p, f) in procs.items():
        try:
            codes[name] = p.wait(timeout=max(1.0, cfg.comm.net.timeout_s - (time.monotonic() - t0)))
        except subprocess.TimeoutExpired:
            p.kill()
            codes[name] = "killed (timeout)"
        f.close()
    return collect(out, cfg, codes, time.monotonic() - t0)


def collect(out: Path, cfg, codes: dict, wall_s: float) -> dict:
    """The team's summary from the robots' folders under ``out``, through the same evaluation as an
    in-process run (robots that wrote no result are listed with an error)."""
    names = [r.name for r in cfg.robots]
    try:
        run = read_run(out, names)
    except DataError as e:  # not one robot finished: the summary still says so, robot by robot
        log.error("%s", e)
        run = None
    summary = evaluate(run, cfg) if run is not None else {"robots": {}}
    unreadable = run.info.get("unreadable", {}) if run is not None else {}
    missing = {n: {"error": f"no result: {unreadable.get(n, 'none written')} (see {n}.log)"} for n in names}
    summary["robots"] = {n: summary["robots"].get(n) or missing[n] for n in names}
    summary["exit_codes"], summary["wall_s"] = codes, wall_s
    write_summary(out / "summary.json", summary)
    (out / "summary.md").write_text(f"{robots_table(summary)}\n\n{network_table(summary)}")
    return summary
