import time

from dslam.core.timing import StageClock


def test_nested_stages_count_their_own_time_once():
    clock = StageClock()
    with clock.stage("outer"):
        time.sleep(0.02)
        with clock.stage("inner"):
            time.sleep(0.03)
    s = clock.as_dict()
    assert 0.015 < s["outer"] < 0.03 + 0.02  # the inner stage's 30 ms is not in the outer one's
    assert s["inner"] >= 0.025


def test_a_stage_keeps_its_time_when_the_body_raises():
    clock = StageClock()
    try:
        with clock.stage("fails"):
            time.sleep(0.01)
            raise ValueError
    except ValueError:
        pass
    with clock.stage("fails"):
        pass
    assert clock.as_dict()["fails"] >= 0.009 and clock._open == []


def test_stages_named_by_enum_are_kept_by_their_value():
    from dslam.results import Stage

    clock = StageClock()
    with clock.stage(Stage.LOOPS):
        pass
    assert list(clock.as_dict()) == ["loops"]


def _spin(seconds: float) -> None:
    end = time.process_time() + seconds
    while time.process_time() < end:
        pass


def test_cpu_seconds_count_work_not_waiting_and_nest_like_wall_seconds():
    clock = StageClock()
    with clock.stage("outer"):
        time.sleep(0.05)  # waiting: wall time, next to no CPU
        with clock.stage("inner"):
            _spin(0.05)
    cpu, wall = clock.cpu_dict(), clock.as_dict()
    assert cpu["outer"] < 0.02 and wall["outer"] >= 0.045
    assert cpu["inner"] >= 0.045  # the spin is the inner stage's, not the outer one's
