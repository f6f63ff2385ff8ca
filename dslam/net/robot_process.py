"""One robot as its own process (``dslam robot CONFIG --name r1``): it replays its part of the dataset,
talks to its peers only over Zenoh, and writes its own results folder.

A robot killed and started again with ``--resume`` rebuilds itself from ``out/checkpoint``
(:mod:`dslam.robot.journal`) and carries on from the frame after its last keyframe; its peers keep
running meanwhile and resend what it missed when it asks.

Outputs in ``out``: a results folder of one robot, as an in-process run writes it (``robots/<robot>/``,
``truth/<robot>.npz`` for evaluation only, ``messages.csv``, trajectories, maps), with the bus counts,
delivery latency and CPU time in ``robots.<robot>.net``, and its own ``summary.json`` from the same
evaluation; ``dslam team`` evaluates the robots' folders together (docs/outputs.md).
"""

from __future__ import annotations

import logging
import shutil
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from dslam.comm.envelope import team_key
from dslam.comm.reliable import peers_state, restore_peers
from dslam.comm.zenoh_bus import ZenohBus
from dslam.config import DslamConfig, write_config
from dslam.config.schema import Pace
from dslam.core.errors import ConfigError
from dslam.core.progress import NullProgress, Progress
from dslam.datasets.registry import build_views
from dslam.eval.evaluate import evaluate
from dslam.eval.outputs import write_exports
from dslam.eval.summary import write_summary
from dslam.results import Truth, read_run, write_messages, write_robot, write_run_info, write_truth
from dslam.results.store import ROBOTS, TRUTH
from dslam.robot import Robot
from dslam.robot.back_half import make_back_half
from dslam.robot.journal import Journal, KeyframeRecord, MessageRecord, read_journal, read_state

log = logging.getLogger(__name__)
_NO_POINTS, _NO_TIMES = np.zeros((0, 3)), np.zeros(0)


def _views(cfg: DslamConfig, name: str):
    names = [r.name for r in cfg.robots]
    if name not in names:
        raise ConfigError(f"robot {name!r} is not in the config (robots: {', '.join(names)})")
    _, views = build_views(cfg)
    return {v.spec.name: v for v in views}


def restore(robot: Robot, bus: ZenohBus, folder: Path, times) -> tuple[int, int]:
    """Rebuild ``robot`` from its checkpoint; returns the next frame to process and the journal's length at
    the last mark (0 and 0 without a checkpoint)."""
    state = read_state(folder)
    if state is None:
        return 0, 0
    next_frame, poses, peers, journal_bytes = state
    robot.publisher.muted = True
    for record in read_journal(folder, upto=journal_bytes):
        match record:
            case KeyframeRecord(keyframe=kf):
                if kf.frame_index >= next_frame or kf.id != len(robot.keyframes):
                    continue  # journaled after the last state mark: it is made again
                robot.restore_keyframe(kf)
            case MessageRecord(sender=sender, t=t, payload=payload):
                robot.on_message(sender, payload, t)
    robot.publisher.muted = False
    robot.front.resume(poses[:next_frame], times[:next_frame])
    restore_peers(bus.endpoint, peers)
    log.info("%s: resumed at frame %d with %d keyframes", robot.name, next_frame, len(robot.keyframes))
    return next_frame, journal_bytes


def run_robot(cfg: DslamConfig, name: str, out: str | Path, progress: Progress = NullProgress(),
              resume: bool = False) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_config(cfg, out / "config.yaml")
    views = _views(cfg, name)
    view = views[name]
    bus = ZenohBus(name, cfg.comm.zenoh, team_key(cfg.comm.auth.key, cfg.comm.auth.key_env),
                   members={r.name for r in cfg.robots})
    ckpt = out / "checkpoint"
    for stale in (ROBOTS, TRUTH):  # an earlier run's result must not stand for this one's
        shutil.rmtree(out / stale, ignore_errors=True)
    # the truth first (evaluation only): the team's joint frame needs the reference's start even when the
    # reference robot itself fails
    for v in dict.fromkeys([name, cfg.backend.reference or cfg.robots[0].name]):
        if (truth := Truth.of_view(views[v])) is not None:
            write_truth(out, v, truth)
    try:
        robot = Robot(name, cfg, bus)
        if not resume and ckpt.exists():
            shutil.rmtree(ckpt)
        first, marked = restore(robot, bus, ckpt, view.times) if resume else (0, 0)
        # only the journal up to the last mark counts: what came after is made or received again
        robot.journal = journal = Journal(ckpt, truncate_to=marked)
        net = cfg.comm.net
        time.sleep(0.5)  # let the sessions connect before the first submap
        if first:  # resumed: what peers may have missed just before the stop goes out again
            log.info("%s: sent the last %d submaps and loops again", name, robot.publisher.resend_recent())
        wall0, cpu0 = time.monotonic() - (
            float(view.times[first]) / net.speed if first < len(view) else 0.0
        ), time.process_time()
        half = make_back_half(net.back_half, _back_half(robot, bus, journal), net.back_half_queue,
                              f"{name}-back-half", net.back_half_nice)
        with progress.task(name, len(view) - first) as bar:
            try:
                for i in range(first, len(view)):
                    t = float(view.times[i])
                    late = 0.0  # behind the scan's due time (realtime pace), once awake
                    if net.pace is Pace.REALTIME:
                        due = wall0 + t / net.speed
                        delay = due - time.monotonic()  # one reading: a second one may lie past due
                        if delay > 0:
                            time.sleep(delay)
                        late = max(time.monotonic() - due, 0.0)
                    t0 = time.perf_counter()
                    frame = view.frame(i)
                    t1 = time.perf_counter()
                    pose, points, labels = robot.odometry(frame)
                    t2 = time.perf_counter()
                    # the back half needs the frame's index, time and fix, not its raw points
                    half.submit((i, t, replace(frame, points=_NO_POINTS, timestamps=_NO_TIMES, labels=None),
                                 pose, points, labels), late, t1 - t0, t2 - t1)
                    bar.advance()
            except BaseException:
                half.close(reraise=False)  # this error is the one to report
                raise
            half.close()  # every scan handed over is done (or the worker's error is raised here)
        bus.linger(net.linger_s, float(view.times[-1]) if len(view) else 0.0, net.speed)
        robot.finish()
        journal.close()
        result = robot.result({**_net(bus, time.monotonic() - wall0, time.process_time() - cpu0),
                               "back_half": half.mode.value, "back_half_waits": half.waits,
                               "scan_latency_ms": half.latency.summary()})
    finally:
        bus.close()
    write_robot(out, result)
    write_messages(out / "messages.csv", bus.stats.records)
    write_run_info(out, {"robots": [name]})
    run = read_run(out)
    write_exports(out, run, maps=cfg.mapping.enabled)
    summary = evaluate(run, cfg)
    write_summary(out / "summary.json", summary)
    return summary


def _back_half(robot: Robot, bus: ZenohBus, journal: Journal):
    """What follows a scan's odometry in a networked robot: peers' messages, the robot's own steps, and
    the checkpoint's mark after each keyframe (with the odometry poses of the frames done so far)."""

    def work(i: int, t: float, frame, pose, points, labels) -> None:
        bus.step(t)
        n_kf = len(robot.keyframes)
        robot.after_odometry(frame, pose, points, labels)
        if len(robot.keyframes) > n_kf:
            journal.mark(i + 1, robot.front.odom.poses[: i + 1], peers_state(bus.endpoint))

    return work


def _net(bus, wall_s: float, cpu_s: float) -> dict:
    """What only a networked robot has: its bus counts, delivery latency, bytes on the wire, CPU time."""
    lat = np.array(bus.latency_s)
    return {"wall_s": wall_s, "cpu_s": cpu_s, "cpu_share": cpu_s / max(wall_s, 1e-9),
            "bus": dict(bus.endpoint.counts),
            "bytes_sent": int(bus.stats.by_robot().get(bus.robot, {}).get("sent_bytes", 0)),
            "records_not_kept": bus.stats.not_kept,
            "latency_ms": {"median": float(np.median(lat) * 1000) if len(lat) else None,
                           "p95": float(np.percentile(lat, 95) * 1000) if len(lat) else None,
                           "messages": int(len(lat))}}
