"""The back half of a networked robot: in order, beside the odometry, bounded, errors never lost."""

import os
import threading
import time

import pytest

from dslam.config.schema import BackHalfMode
from dslam.core.timing import StageClock
from dslam.robot.back_half import InlineBackHalf, ThreadBackHalf, make_back_half


def test_the_worker_runs_every_scan_in_order_in_one_other_thread():
    seen, threads = [], set()

    def work(i):
        seen.append(i)
        threads.add(threading.get_ident())

    half = ThreadBackHalf(work, max_queue=4)
    for i in range(100):
        half.submit((i,), 0.0, 0.0, 0.0)
    half.close()
    assert seen == list(range(100))
    assert threads and threading.get_ident() not in threads and len(threads) == 1


def test_the_odometry_is_not_held_up_until_the_queue_is_full():
    gate, started, blocked = threading.Event(), threading.Event(), threading.Event()

    def work(i):
        started.set()
        gate.wait()  # a slow loop query

    half = ThreadBackHalf(work, max_queue=3)
    half.submit((0,), 0.0, 0.0, 0.0)
    started.wait(5)
    for i in range(1, 4):  # the worker is busy: three more scans go into the queue at once
        half.submit((i,), 0.0, 0.0, 0.0)
    assert half.waits == 0

    def one_more():
        half.submit((4,), 0.0, 0.0, 0.0)
        blocked.set()

    reader = threading.Thread(target=one_more)
    reader.start()
    assert not blocked.wait(0.3)  # the fifth has no room: the reader waits for the worker
    gate.set()
    reader.join(5)
    half.close()
    assert blocked.is_set() and half.waits == 1


def test_a_worker_error_reaches_the_reader_and_later_scans_are_not_worked_on():
    done, gate = [], threading.Event()

    def work(i):
        gate.wait(5)  # every scan is queued before the worker gets to the bad one
        if i == 3:
            raise ValueError("bad submap")
        done.append(i)

    half = ThreadBackHalf(work, max_queue=100)
    for i in range(10):
        half.submit((i,), 0.0, 0.0, 0.0)
    gate.set()
    with pytest.raises(ValueError, match="bad submap"):
        half.close()
    assert done == [0, 1, 2]


def test_a_worker_error_stops_the_reader_at_its_next_scan():
    def work(i):
        raise ValueError(f"bad submap {i}")

    half = ThreadBackHalf(work, max_queue=2)
    with pytest.raises(ValueError, match="bad submap 0"):
        for i in range(1000):  # the failed worker drains: the reader never hangs on its queue
            half.submit((i,), 0.0, 0.0, 0.0)
    half.close()  # the error was reported once


class _DiesAfterOneScan(ThreadBackHalf):
    def _run(self) -> None:  # a thread that ends without an error, as if killed
        self._q.get()


def test_a_worker_thread_that_died_stops_the_reader_on_the_full_queue_and_close_says_so():
    half = _DiesAfterOneScan(lambda i: None, max_queue=1)
    with pytest.raises(RuntimeError, match="has stopped"):
        for i in range(10):  # one taken, one queued, then the queue stays full
            half.submit((i,), 0.0, 0.0, 0.0)
    with pytest.raises(RuntimeError, match="1 scans undone"):
        half.close()


def test_a_reader_that_failed_drops_the_scans_still_queued():
    done, gate, started = [], threading.Event(), threading.Event()

    def work(i):
        started.set()
        gate.wait(5)
        done.append(i)

    half = ThreadBackHalf(work, max_queue=10)
    for i in range(5):
        half.submit((i,), 0.0, 0.0, 0.0)
    started.wait(5)
    closer = threading.Thread(target=half.close, kwargs={"reraise": False})
    closer.start()
    while not half._failed:  # the reader's failure is known before the worker goes on
        time.sleep(0.001)
    gate.set()
    closer.join(5)
    assert not closer.is_alive() and done == [0]  # the one under way finishes; the rest are dropped


@pytest.mark.parametrize("make", [lambda: InlineBackHalf(lambda i: time.sleep(0.001)),
                                  lambda: ThreadBackHalf(lambda i: time.sleep(0.001), max_queue=4)],
                         ids=["inline", "thread"])
def test_latency_parts_add_up_per_scan(make):
    half = make()
    for i in range(20):
        half.submit((i,), late_s=0.005, read_s=0.002, odometry_s=0.01)
    half.close()
    s = half.latency.summary()
    assert s["scans"] == 20 and s["odometry"]["median"] == pytest.approx(10.0)
    assert s["late"]["median"] == pytest.approx(5.0) and s["read"]["median"] == pytest.approx(2.0)
    assert s["pose"]["median"] == pytest.approx(17.0)
    parts = [half.latency.parts[k] for k in ("pose", "queue", "back_half", "total")]
    for pose, queued, work, total in zip(*parts):
        assert work >= 0.001 and total == pytest.approx(pose + queued + work)
    assert (max(half.latency.parts["queue"]) > 0.001) == (half.mode is BackHalfMode.THREAD)  # scans waited


def test_make_back_half_follows_the_mode():
    assert isinstance(make_back_half(BackHalfMode.INLINE, print, 5), InlineBackHalf)
    half = make_back_half(BackHalfMode.THREAD, print, 5)
    assert isinstance(half, ThreadBackHalf)
    half.close()


def test_stages_entered_in_two_threads_nest_in_their_own_thread():
    clock, inside = StageClock(), threading.Event()
    release = threading.Event()

    def worker():
        with clock.stage("loops"):
            inside.set()
            release.wait(5)

    t = threading.Thread(target=worker)
    t.start()
    inside.wait(5)
    with clock.stage("odometry"):  # opened while "loops" is open in the other thread: not inside it
        release.wait(0.2)
    release.set()
    t.join()
    # "loops" was open all the while "odometry" ran: it keeps that time (one shared stack would have
    # taken odometry's time off it as if nested)
    assert clock.seconds["odometry"] >= 0.2 and clock.seconds["loops"] >= clock.seconds["odometry"]


@pytest.mark.skipif(not hasattr(os, "setpriority"), reason="thread priorities: Linux")
def test_the_worker_runs_nicer_than_the_reader():
    niceness = []
    mine = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    half = ThreadBackHalf(lambda: niceness.append(os.getpriority(os.PRIO_PROCESS, threading.get_native_id())),
                          max_queue=2, nice=5)
    half.submit((), 0.0, 0.0, 0.0)
    half.close()
    assert niceness == [min(mine + 5, 19)]
    assert os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) == mine  # the reader's stays
