import time
from types import SimpleNamespace

import pytest

from dslam.core import timing
from dslam.core.timing import StageClock


class FakeClocks:
    """Wall and CPU clocks that move only when told: the stages' sums are exact, whatever the load."""

    def __init__(self):
        self.wall = self.cpu = 0.0

    def wait(self, s):  # wall time passes, no CPU
        self.wall += s

    def work(self, s):  # both pass
        self.wall += s
        self.cpu += s


@pytest.fixture
def clocks(monkeypatch):
    c = FakeClocks()
    # the timing module's own view of ``time``, so no other module's clock changes
    fake = SimpleNamespace(perf_counter=lambda: c.wall, process_time=lambda: c.cpu)
    monkeypatch.setattr(timing, "time", fake)
    return c


def test_nested_stages_count_their_own_time_once(clocks):
    clock = StageClock()
    with clock.stage("outer"):
        clocks.wait(0.02)
        with clock.stage("inner"):
            clocks.wait(0.03)
        clocks.wait(0.01)
    s = clock.as_dict()
    assert s == pytest.approx({"outer": 0.03, "inner": 0.03})  # the inner 30 ms are not the outer stage's


def test_a_stage_keeps_its_time_when_the_body_raises(clocks):
    clock = StageClock()
    try:
        with clock.stage("fails"):
            clocks.wait(0.01)
            raise ValueError
    except ValueError:
        pass
    with clock.stage("fails"):
        clocks.wait(0.002)
    assert clock.as_dict()["fails"] == pytest.approx(0.012) and clock._open == []


def test_the_real_clocks_are_read():
    clock = StageClock()
    with clock.stage("sleep"):
        time.sleep(0.01)
    assert clock.as_dict()["sleep"] >= 0.009  # a lower bound only: a loaded machine sleeps longer


def test_stages_named_by_enum_are_kept_by_their_value():
    from dslam.results import Stage

    clock = StageClock()
    with clock.stage(Stage.LOOPS):
        pass
    assert list(clock.as_dict()) == ["loops"]


def test_cpu_seconds_count_work_not_waiting_and_nest_like_wall_seconds(clocks):
    clock = StageClock()
    with clock.stage("outer"):
        clocks.wait(0.05)  # waiting: wall time, no CPU
        with clock.stage("inner"):
            clocks.work(0.04)
        clocks.work(0.01)
    cpu, wall = clock.cpu_dict(), clock.as_dict()
    assert cpu == pytest.approx({"outer": 0.01, "inner": 0.04})  # the inner work is the inner stage's
    assert wall == pytest.approx({"outer": 0.06, "inner": 0.04})
