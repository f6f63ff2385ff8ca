"""One robot as its own process (``dslam robot CONFIG --name r1``): it replays its part of the dataset,
talks to its peers only over Zenoh, and writes its own results folder.

A robot killed and started again with ``--resume`` rebuilds itself from ``out/checkpoint``
(:mod:`dslam.net.journal`) and carries on from the frame after its last keyframe; its peers keep
running meanwhile and resend what it missed when it asks.

Outputs in ``out``: ``config.yaml``, ``summary.json`` (the robot's summary, own-frame metrics, accepted
loops, bus counts, delivery latency, bytes, CPU time), ``trajectories/<robot>_est`` (own frame) and, for
the launcher's joint evaluation, ``shared.npy`` (its poses in the reference robot's frame, when it has
one) and ``gt_shared.npy`` (the truth in the reference robot's start frame; evaluation only: the robot
never reads it).
"""

from __future__ import annotations

import logging
import shutil
import time
from pathlib import Path

import numpy as np

from dslam.comm.envelope import team_key
from dslam.comm.reliable import peers_state, restore_peers
from dslam.comm.zenoh_bus import ZenohBus
from dslam.config import DslamConfig, write_config
from dslam.config.schema import Pace
from dslam.datasets.registry import build_views
from dslam.errors import ConfigError
from dslam.eval.metrics import evaluate_trajectory
from dslam.eval.summary import write_summary
from dslam.eval.trajectory_io import write_trajectory
from dslam.geometry import inv
from dslam.net.journal import Journal, read_journal, read_state
from dslam.progress import NullProgress, Progress
from dslam.robot import Robot

log = logging.getLogger(__name__)


def _views(cfg: DslamConfig, name: str):
    names = [r.name for r in cfg.robots]
    if name not in names:
        raise ConfigError(f"robot {name!r} is not in the config (robots: {', '.join(names)})")
    _, views = build_views(cfg)
    return {v.spec.name: v for v in views}


def restore(robot: Robot, bus: ZenohBus, folder: Path, times) -> int:
    """Rebuild ``robot`` from its checkpoint; returns the next frame to process (0 without one)."""
    state = read_state(folder)
    if state is None:
        return 0
    next_frame, poses, peers = state
    robot.replaying = True
    for event in read_journal(folder):
        if event[0] == "keyframe":
            kf = event[1]
            if kf.frame_index >= next_frame or kf.id != len(robot.keyframes):
                continue  # journaled after the last state mark: it is made again
            robot.selector.keyframes.append(kf)
            robot._publish(kf)
        else:
            _, sender, t, payload = event
            robot.on_message(sender, payload, t)
    robot.replaying = False
    robot.odom.resume(poses[:next_frame])
    robot.times = [float(t) for t in times[:next_frame]]
    restore_peers(bus.endpoint, peers)
    log.info("%s: resumed at frame %d with %d keyframes", robot.name, next_frame, len(robot.keyframes))
    return next_frame


def run_robot(cfg: DslamConfig, name: str, out: str | Path, progress: Progress = NullProgress(),
              resume: bool = False) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_config(cfg, out / "config.yaml")
    views = _views(cfg, name)
    view = views[name]
    bus = ZenohBus(name, cfg.comm.zenoh, team_key(cfg.comm.auth.key, cfg.comm.auth.key_env))
    ckpt = out / "checkpoint"
    try:
        robot = Robot(name, cfg, bus)
        if not resume and ckpt.exists():
            shutil.rmtree(ckpt)
        first = restore(robot, bus, ckpt, view.times) if resume else 0
        robot.journal = journal = Journal(ckpt)
        net = cfg.comm.net
        time.sleep(0.5)  # let the sessions connect before the first submap
        wall0, cpu0 = time.monotonic() - (float(view.times[first]) / net.speed if first < len(view) else 0.0), \
            time.process_time()
        with progress.task(name, len(view) - first) as bar:
            for i in range(first, len(view)):
                t = float(view.times[i])
                if net.pace is Pace.REALTIME:
                    delay = wall0 + t / net.speed - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                bus.step(t)
                n_kf = len(robot.keyframes)
                robot.step(view.frame(i))
                if len(robot.keyframes) > n_kf:
                    journal.mark(i + 1, robot.odom.poses, peers_state(bus.endpoint))
                bar.advance()
        bus.linger(net.linger_s, float(view.times[-1]) if len(view) else 0.0, net.speed)
        robot.finish()
        journal.close()
        summary = _summary(robot, bus, view, views, cfg, time.monotonic() - wall0, time.process_time() - cpu0)
        _write(out, robot, view, views, cfg)
    finally:
        bus.close()
    write_summary(out / "summary.json", summary)
    return summary


def _summary(robot, bus, view, views, cfg, wall_s, cpu_s) -> dict:
    s = {"robot": robot.name, **robot.summary(), "wall_s": wall_s, "cpu_s": cpu_s,
         "cpu_share": cpu_s / max(wall_s, 1e-9), "stages_s": dict(robot.stages_s),
         "bus": dict(bus.endpoint.counts), "in_shared_frame": robot.T_reference_own() is not None,
         "bytes_sent": int(sum(r.bytes for r in bus.stats.records if r.receiver == "*")),
         "submaps_received_total": sum(len(m) for m in robot.peer_submaps.values())}
    lat = np.array(bus.latency_s)
    s["latency_ms"] = {"median": float(np.median(lat) * 1000) if len(lat) else None,
                       "p95": float(np.percentile(lat, 95) * 1000) if len(lat) else None, "messages": int(len(lat))}
    if view.gt_poses is not None:
        s.update(evaluate_trajectory(robot.corrected_poses(), view.gt_poses, cfg.eval.rpe_segments_m).as_dict())
    return s


def _write(out: Path, robot, view, views, cfg) -> None:
    write_trajectory(out / "trajectories" / f"{robot.name}_est", robot.corrected_poses(), view.times)
    T = robot.T_reference_own()
    if T is not None:
        np.save(out / "shared.npy", T[None] @ robot.corrected_poses())
    ref = views.get(robot.reference)
    if view.gt_world is not None and ref is not None and ref.T_world_start is not None:
        np.save(out / "gt_shared.npy", inv(ref.T_world_start)[None] @ view.gt_world)
