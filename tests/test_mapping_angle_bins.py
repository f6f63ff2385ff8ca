import warnings

import numpy as np
import pytest

from dslam.mapping.angle_bins import _direction, _tables, angle_bins, pseudo_angle


def formula(points, e0, step_el, step_az, cols):
    """The range image's bins as it computed them before the tables, written out."""
    x, y, z = np.ascontiguousarray(points.T)
    r = np.sqrt(x * x + y * y + z * z)
    el = np.degrees(np.arcsin(np.clip(z / np.maximum(r, 1e-9), -1, 1)))
    az = np.degrees(np.arctan2(y, x))
    az = np.where(az < 0.0, az + 360.0, az)
    i = np.floor((el - e0) / step_el).astype(np.int64)
    j = np.floor(az / step_az).astype(np.int64)
    j[j >= cols] = 0
    return i, j


def tables(points, e0, step_el, step_az, cols):
    x, y, z = np.ascontiguousarray(points.T)
    return angle_bins(x, y, z, np.sqrt(x * x + y * y + z * z), e0, step_el, step_az, cols)


def on_edges(rng, n, e0, step_el, step_az):
    """Directions at bin edges (elevation and azimuth both), at many ranges."""
    e = np.radians(e0 + step_el * rng.integers(-200, 250, n))
    a = np.radians(step_az * rng.integers(-1000, 1000, n))
    r = rng.uniform(0.01, 150, n)
    return np.c_[r * np.cos(e) * np.cos(a), r * np.cos(e) * np.sin(a), r * np.sin(e)]


SPECIAL = np.array([[0, 0, 0], [0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0],
                    [-1, -0.0, 0], [-1, 0.0, 0], [-0.0, 1, 0], [-0.0, -1, 0], [1, -1e-300, 0],
                    [-1, -1e-300, 0],
                    [1, 1, 1], [-1, -1, -1], [np.inf, 1, 0], [1, np.inf, 0], [-np.inf, -1, 2],
                    [5, 3, np.inf], [np.nan, 1, 1], [1, np.nan, 1], [1, 1, np.nan], [1e300, 1e300, 1e300],
                    [1e-300, 1e-300, 1e-300], [-1e-300, 1e-300, -1e-300],
                    [-0.0, 0.0, 1], [-0.0, -0.0, -1], [0.0, -0.0, 2],  # the origin's azimuth, signed
                    [1e-310, 1e-302, 5], [-1e-305, -1e-300, 1], [3e-320, -5e-324, 1], [1e-320, 1e-310, 0]],
                   float)  # last row: subnormal directions of uneven x / y


@pytest.mark.parametrize("params", [(-26.0, 0.45, 0.4, 900), (-30.0, 0.2, 0.1, 3600),
                                    (-89.0, 1.0, 0.01, 36000), (-4294967322.0, 1.0, 0.4, 900)])
def test_the_tables_give_the_formulas_bins_on_edges_axes_and_random_points(params):
    rng = np.random.default_rng(7)
    scales = rng.choice([1e-4, 1.0, 30.0, 400.0], size=(400_000, 1))
    points = np.vstack([rng.normal(size=(400_000, 3)) * scales, on_edges(rng, 200_000, *params[:3]), SPECIAL])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # not finite points: both cast NaN to an integer
        expected, got = formula(points, *params), tables(points, *params)
    np.testing.assert_array_equal(got[0], expected[0])
    np.testing.assert_array_equal(got[1], expected[1])


def test_the_tables_are_used_for_most_points_and_only_ambiguous_buckets_fall_back():
    elevation, azimuth = _tables(-26.0, 0.45, 0.4, 900)
    for t in (elevation, azimuth):
        unsure = np.mean(t.bins == t.unsure)
        assert 0 < unsure < 0.02  # the bin edges' buckets (and the guards), no more
        assert t.bins[0] == t.unsure and t.bins[-1] == t.unsure


def test_the_pseudo_angle_increases_with_the_angle_and_inverts():
    theta = np.linspace(-np.pi / 2, 1.5 * np.pi, 10_001)
    p = pseudo_angle(np.cos(theta), np.sin(theta))
    assert np.all(np.diff(p) > 0) and p[0] == pytest.approx(-1) and p[-1] == pytest.approx(3)
    x, y = _direction(p)
    np.testing.assert_allclose(np.arctan2(y, x), np.arctan2(np.sin(theta), np.cos(theta)), atol=1e-12)
