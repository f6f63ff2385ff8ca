"""Where a networked robot runs what follows each scan's odometry: in the caller's thread after it
(``inline``), or in a worker thread beside it (``thread``), so that loop detection, the back end and the
map never hold up the next scan's odometry.

The odometry (KISS-ICP) stays in the thread that reads the scans; the worker takes each scan's pose and
points from a bounded queue, in order, and runs the robot's :meth:`~dslam.robot.Robot.after_odometry` with
the bus and the journal (every robot state but the odometry's changes in that one thread). A full queue
holds the reader back (counted as ``waits``): the worker never falls more than ``queue`` scans behind. An
error in the worker is raised in the reading thread at its next scan, or at :meth:`close`. The worker runs
at a lower scheduling priority (``nice``, Linux: a thread's own niceness) so that where the two compete for
a core the odometry goes first and the worker catches up in the time between scans.

Latency per scan, milliseconds, in ``robots.<r>.net.scan_latency_ms``: ``late`` (how long after the scan
was due, at its timestamp in a realtime run, the reader got to it: what an inline back half holds it up
by), ``read`` (the scan read or rendered), ``odometry`` (KISS-ICP's call), ``pose`` (due to pose out:
``late`` + ``read`` + ``odometry``), ``queue`` (the scan waiting for the worker), ``back_half`` (the worker's
work on it) and ``total`` (due to map and loops done).
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dslam.config.schema import BackHalfMode

log = logging.getLogger(__name__)

MAX_SCANS_KEPT = 200_000  # latency records kept (the latest); about 6 h of a 10 Hz sensor


@dataclass
class ScanJob:
    """One scan handed from the odometry to the back half: what ``work`` gets, and its times (s)."""

    payload: tuple
    late_s: float  # after its due time, when the reader got to the scan
    read_s: float  # reading (or rendering) the scan
    odometry_s: float
    handed_at: float  # perf_counter when the odometry handed it over


class LatencyLog:
    """Per-scan latency parts, seconds, the latest ``MAX_SCANS_KEPT`` of each."""

    PARTS = ("late", "read", "odometry", "pose", "queue", "back_half", "total")

    def __init__(self) -> None:
        self.parts = {k: deque(maxlen=MAX_SCANS_KEPT) for k in self.PARTS}
        self._lock = threading.Lock()

    def add(self, job: ScanJob, started: float, done: float) -> None:
        pose = job.late_s + job.read_s + job.odometry_s
        parts = (job.late_s, job.read_s, job.odometry_s, pose, started - job.handed_at, done - started,
                 pose + done - job.handed_at)
        with self._lock:
            for k, v in zip(self.PARTS, parts):
                self.parts[k].append(v)

    def summary(self) -> dict:
        """{part: {"median", "p99", "max"}} in milliseconds, and the number of scans."""
        with self._lock:
            out = {"scans": len(self.parts["total"])}
            for k, d in self.parts.items():
                a = np.array(d) * 1000.0
                out[k] = ({"median": float(np.median(a)), "p99": float(np.percentile(a, 99)),
                           "max": float(a.max())} if len(a) else None)
            return out


class InlineBackHalf:
    """The back half in the caller's thread, right after each scan's odometry."""

    mode = BackHalfMode.INLINE

    def __init__(self, work: Callable[..., None]):
        self.work, self.latency, self.waits = work, LatencyLog(), 0

    def submit(self, payload: tuple, late_s: float, read_s: float, odometry_s: float) -> None:
        started = time.perf_counter()
        job = ScanJob(payload, late_s, read_s, odometry_s, started)
        self.work(*payload)
        self.latency.add(job, started, time.perf_counter())

    def close(self, reraise: bool = True) -> None:
        """Nothing is pending in the caller's thread."""


class ThreadBackHalf:
    """The back half in one worker thread fed by a queue of at most ``max_queue`` scans."""

    mode = BackHalfMode.THREAD
    _STOP = None

    def __init__(self, work: Callable[..., None], max_queue: int, name: str = "back-half", nice: int = 0):
        self.work, self.latency, self.waits, self.nice = work, LatencyLog(), 0, nice
        self._q: queue.Queue[ScanJob | None] = queue.Queue(maxsize=max_queue)
        self._error: BaseException | None = None  # the worker's error, until the reader raised it
        self._failed = False  # for good: what comes after an error is not worked on
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, payload: tuple, late_s: float, read_s: float, odometry_s: float) -> None:
        """Hand over one scan's ``payload`` (what ``work`` takes), with how late the reader got to it and
        the seconds of its reading and odometry. Waits while the queue is full, unless the worker died."""
        self._raise()
        job = ScanJob(payload, late_s, read_s, odometry_s, time.perf_counter())
        try:
            self._q.put_nowait(job)
            return
        except queue.Full:
            self.waits += 1
        if not self._put(job):  # a worker that failed drains the queue; one that died cannot
            self._raise()
            raise RuntimeError("the back half's thread has stopped")

    def close(self, reraise: bool = True) -> None:
        """Wait until every scan handed over is done; raise the worker's error if it had one. With
        ``reraise=False`` (the reader failed) the scans still queued are dropped, not worked on."""
        if not reraise:
            self._failed = True
        self._put(self._STOP)
        self._thread.join()
        if reraise:
            self._raise()
            if not self._q.empty():  # a worker that died without an error left scans undone
                raise RuntimeError(f"the back half's thread stopped with {self._q.qsize()} scans undone")

    def _put(self, item: ScanJob | None) -> bool:
        """Put ``item`` in the queue, waiting while it is full; False if the worker thread has stopped."""
        while self._thread.is_alive():
            try:
                self._q.put(item, timeout=0.5)
                return True
            except queue.Full:
                pass
        return False

    def _raise(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def _run(self) -> None:
        try:
            if self.nice:
                _lower_priority(self.nice)
            while (job := self._q.get()) is not self._STOP:
                if self._failed:
                    continue  # after an error: drain, so the reader is never blocked on a full queue
                started = time.perf_counter()
                self.work(*job.payload)
                self.latency.add(job, started, time.perf_counter())
        except BaseException as e:  # handed to the reading thread, which reports it
            log.error("back half failed: %s: %s", type(e).__name__, e)
            self._error, self._failed = e, True
            while self._q.get() is not self._STOP:  # drain until the reader closes
                pass


def _lower_priority(nice: int) -> None:
    """This thread's niceness raised by ``nice`` (on Linux ``setpriority`` of a thread id is the thread's
    alone; raising it needs no privilege). Elsewhere it stays, with a warning."""
    try:
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, min(os.getpriority(os.PRIO_PROCESS, tid) + nice, 19))
    except (AttributeError, OSError) as e:
        log.warning("back half: priority not lowered (%s)", e)


def make_back_half(mode: BackHalfMode, work: Callable[..., None], max_queue: int, name: str = "back-half",
                   nice: int = 0):
    if mode is BackHalfMode.THREAD:
        return ThreadBackHalf(work, max_queue, name, nice)
    return InlineBackHalf(work)
