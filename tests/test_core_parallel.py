import multiprocessing
import os
import threading

import pytest

from dslam.core.parallel import current_threads, thread_map, threads


def test_parts_run_on_several_threads_and_come_back_in_order():
    seen = set()

    def work(x):
        seen.add(threading.current_thread().name)
        return x * x

    assert thread_map(work, range(50)) == [x * x for x in range(50)]
    assert seen == {threading.current_thread().name}  # one thread by default: inline
    seen.clear()
    both = threading.Barrier(2, timeout=10)  # the first two parts can only pass it side by side

    def meet(x):
        if x < 2:
            both.wait()
        return work(x)

    with threads(2):
        assert current_threads() == 2
        assert thread_map(meet, range(50)) == [x * x for x in range(50)]
    assert len(seen) == 2 and all(name.startswith("dslam-part") for name in seen)
    assert current_threads() == 1


def test_a_worker_runs_its_own_parts_inline_and_errors_reach_the_caller():
    def nested(x):
        return current_threads(), thread_map(lambda y: y + x, [1, 2])

    with threads(2):
        assert thread_map(nested, [10, 20]) == [(1, [11, 12]), (1, [21, 22])]  # no pool waits on itself

        def fails(x):
            if x == 3:
                raise ValueError("part 3 failed")
            return x

        with pytest.raises(ValueError, match="part 3"):
            thread_map(fails, range(6))


def test_thread_counts():
    with threads(-1):
        assert current_threads() == len(os.sched_getaffinity(0))
    for bad in (0, -2):
        with pytest.raises(ValueError, match="threads"):
            with threads(bad):
                pass



def _in_child(results):
    with threads(2):
        results.put(thread_map(lambda x: x + 1, range(4)))


def test_a_forked_child_makes_its_own_pool():
    """A process pool's worker forked after the parent used its pool: the inherited pool's threads do not
    exist there, and waiting on them would hang."""
    fork = multiprocessing.get_context("fork")
    with threads(2):
        thread_map(lambda x: x, range(4))  # the parent's pool, with its threads started
    results = fork.Queue()
    child = fork.Process(target=_in_child, args=(results,))
    child.start()
    child.join(timeout=30)
    hung = child.is_alive()
    if hung:
        child.kill()
    assert not hung and results.get(timeout=5) == [1, 2, 3, 4]


def test_threads_cannot_be_set_inside_a_worker():
    def nested(_):
        with threads(2):
            return 0

    with threads(2), pytest.raises(RuntimeError, match="worker thread"):
        thread_map(nested, range(2))
