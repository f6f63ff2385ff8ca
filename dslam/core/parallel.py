"""Worker threads for the numpy and scipy work of one robot's step, where it splits into independent parts.

numpy's array loops release the GIL, so parts of one step that each hold a few milliseconds of work on
large arrays (the scans a keyframe's points are tested against) run on several cores at once from
threads, with the same results as one after the other: each part is computed the same way and the
results come back in order. Parts of a fraction of a millisecond gain nothing: a place query's matches
(scipy's image warps on 50 x 50 pixels) took 8-18 % longer on two threads than on one, a scan's range image
split in halves was no faster.

The number of threads is the caller's, like ``scipy.fft.set_workers``: one (everything inline) unless a
``with threads(n):`` block in this thread says otherwise. The in-process team, whose robots run one after
another, uses every core; a networked robot's back half stays on one thread, beside its odometry. Inside
a worker thread the setting is one again, so parts never split further (no pool waits on itself).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from typing import TypeVar

T = TypeVar("T")
R = TypeVar("R")

_PREFIX = "dslam-part"
_local = threading.local()
_pools: dict[int, ThreadPoolExecutor] = {}
_pools_lock = threading.Lock()


def _forget_pools() -> None:
    """In a forked child (a process pool's worker): the parent's pool threads do not exist there, so a
    pool inherited would wait on them forever; the child makes its own."""
    global _pools_lock
    _pools.clear()
    _pools_lock = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pools)


def _cores() -> int:
    """Cores this process may run on (its affinity where the system says, else all)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def current_threads() -> int:
    """Threads this thread's work may use (1: inline)."""
    return getattr(_local, "threads", 1)


@contextmanager
def threads(n: int) -> Iterator[None]:
    """Within the block, :func:`thread_map` in this thread uses ``n`` threads (-1: one a core the process
    may use). Not in a worker thread: its parts would wait on the pool it is part of."""
    if n == 0 or n < -1:
        raise ValueError(f"threads must be -1 (one a core) or at least 1, not {n}")
    if threading.current_thread().name.startswith(_PREFIX):
        raise RuntimeError("threads() inside a worker thread of dslam.core.parallel: its parts would wait "
                           "on its own pool")
    previous = current_threads()
    _local.threads = _cores() if n == -1 else n
    try:
        yield
    finally:
        _local.threads = previous


def _pool(n: int) -> ThreadPoolExecutor:
    with _pools_lock:
        if n not in _pools:
            _pools[n] = ThreadPoolExecutor(n, thread_name_prefix=_PREFIX)
        return _pools[n]


def thread_map(fn: Callable[[T], R], items: Iterable[T]) -> list[R]:
    """``[fn(x) for x in items]``, the calls spread over :func:`current_threads` threads when there are
    several items and threads; results in the order of ``items``, the first error raised."""
    items = list(items)
    n = current_threads()
    if n <= 1 or len(items) <= 1:
        return [fn(x) for x in items]
    return list(_pool(n).map(fn, items))

