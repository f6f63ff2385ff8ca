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
    with threads(2):
        assert current_threads() == 2
        assert thread_map(work, range(50)) == [x * x for x in range(50)]
    assert all(name.startswith("dslam-part") for name in seen) and current_threads() == 1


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
        assert current_threads() >= 1
    for bad in (0, -2):
        with pytest.raises(ValueError, match="threads"):
            with threads(bad):
                pass

