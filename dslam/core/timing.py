"""Stage timing: exclusive wall and CPU seconds per named stage, kept by one context manager.

``with clock.stage("loops"):`` adds the time spent inside to ``loops``, less the time of any stage
entered inside it, so stages nest (a keyframe's publishing holds loop detection, the back end and the
map) and their sums add up to the time spent in all of them, with no stage counted twice.

Wall seconds are what a robot waits; CPU seconds (``time.process_time``: every thread of the process, so
KISS-ICP's worker threads too) are what it costs, and do not grow when other processes share the cores.
Robots that share one process run one after another, so each robot's stages still hold only its own work.
A networked robot whose back half runs in a worker thread (:mod:`dslam.robot.back_half`) enters stages
from two threads: each thread nests its own stages, and the CPU seconds of stages that ran at the same
time then overlap (the process's total CPU is the sound figure there).
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from enum import Enum


class StageClock:
    def __init__(self) -> None:
        self.seconds: Counter[str] = Counter()
        self.cpu_seconds: Counter[str] = Counter()
        # per thread, per open stage: [wall start, wall seconds of stages inside it, CPU start, CPU inside]
        self._local = threading.local()
        self._lock = threading.Lock()

    @property
    def _open(self) -> list[list[float]]:
        if not hasattr(self._local, "open"):
            self._local.open = []
        return self._local.open

    @contextmanager
    def stage(self, name: str | Enum) -> Iterator[None]:
        name = name.value if isinstance(name, Enum) else name
        entry = [time.perf_counter(), 0.0, time.process_time(), 0.0]
        opened = self._open
        opened.append(entry)
        try:
            yield
        finally:
            opened.pop()
            elapsed, cpu = time.perf_counter() - entry[0], time.process_time() - entry[2]
            with self._lock:
                self.seconds[name] += elapsed - entry[1]
                self.cpu_seconds[name] += cpu - entry[3]
            if opened:
                opened[-1][1] += elapsed
                opened[-1][3] += cpu

    def as_dict(self) -> dict[str, float]:
        """Wall seconds per stage."""
        return dict(self.seconds)

    def cpu_dict(self) -> dict[str, float]:
        """CPU seconds per stage."""
        return dict(self.cpu_seconds)
