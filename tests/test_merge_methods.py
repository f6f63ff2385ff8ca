import numpy as np
import pytest

from dslam.core.errors import ConfigError
from dslam.merge.grid import MapTransform
from dslam.merge.methods import MergeParams, Refiner, estimate, parse_method, refine
from dslam.merge.search import SearchParams
from dslam.merge.smm import smm
from tests.helpers import moved_grid, room_grid

TRUTH = MapTransform(6.0, -4.0, np.radians(137.0))


def _ok(T, truth=TRUTH, cells=2.0, deg=1.0):
    e = T.error_to(truth)
    return e[0] <= cells and np.degrees(e[1]) <= deg


@pytest.fixture(scope="module")
def pair():
    g = room_grid(seed=5)
    return g, moved_grid(g, TRUTH)


def test_smm_finds_the_transform_over_the_full_circle(pair):
    a, b = pair
    hyps = smm(a, b)
    assert _ok(hyps[0].T, cells=3.0, deg=2.0) and hyps[0].score >= hyps[-1].score


@pytest.mark.parametrize("refiner", list(Refiner))
def test_every_refiner_recovers_the_transform_from_a_rough_guess(pair, refiner):
    a, b = pair
    guess = MapTransform(TRUTH.dx + 2.5, TRUTH.dy - 2.0,
                         TRUTH.theta + (0.0 if refiner is Refiner.ACO else np.radians(2)))
    p = MergeParams(refine_half=(4.0, 4.0, np.radians(3.0)),
                    search=SearchParams(grid_step=(1.0, 1.0, np.radians(1.0)), walk_steps=800))
    best = refine(a, b, guess, p, refiner)[0]
    assert _ok(best.T), (refiner, best.T)


@pytest.mark.parametrize("method", ["smm+aco", "smm+pso", "smm+hill"])
def test_pipelines_estimate_from_nothing(pair, method):
    a, b = pair
    assert _ok(estimate(a, b, MergeParams(method=method))[0].T)


def test_a_global_search_alone_runs_on_the_same_interface(pair):
    a, b = pair
    hyps = estimate(a, b, MergeParams(method="random_walk", search=SearchParams(walk_steps=300)))
    assert len(hyps) >= 1 and np.isfinite(hyps[0].score)


def test_unknown_methods_are_config_errors():
    assert parse_method("smm+aco") == (True, Refiner.ACO) and parse_method("hill") == (False, Refiner.HILL)
    for bad in ("smm+ants", "fast", "smm+aco+pso"):
        with pytest.raises(ConfigError, match="unknown merge method"):
            parse_method(bad)


def test_smm_shifts_of_equal_counts_are_ordered_by_lag_not_by_fft_noise():
    from dslam.merge.smm import _Correlator

    near_a = np.zeros((30, 70), bool)
    near_a[10, 5:55] = True  # a wall: a single cell of B lands on it at 50 shifts, one cell each
    shifts = _Correlator(near_a, np.zeros((1, 2))).shifts(np.zeros((1, 2)), 3)
    assert shifts == [(5.0, 10.0), (9.0, 10.0), (13.0, 10.0)]  # the lowest lags, 3 cells apart


def test_smm_shifts_reach_negative_lags_through_the_wrap_around():
    from dslam.merge.smm import _Correlator

    near_a = np.zeros((40, 40), bool)
    near_a[0:6, 0:6] = True  # a 6 x 6 block of A at its corner; B a 10 x 10 block at (4..13, 4..13)
    b = 4.0 + np.stack(np.meshgrid(np.arange(10.0), np.arange(10.0)), axis=-1).reshape(-1, 2)
    # B covers all 36 cells of A's block at the 25 shifts (-8..-4, -8..-4), image lags -4..0 (wrapped):
    # the lowest first, 3 cells apart
    assert _Correlator(near_a, b).shifts(b, 3) == [(-8.0, -8.0), (-4.0, -8.0), (-8.0, -4.0)]
