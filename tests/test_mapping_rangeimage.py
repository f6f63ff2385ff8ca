"""The range image of one scan and its see-through test (dslam/mapping/rangeimage.py)."""

import numpy as np
import pytest

from dslam.mapping.rangeimage import RangeImage, RangeImageParams, _pixels, evidence_many
from tests.helpers import wall_at


def test_range_image_sees_through_free_space_only():
    wall = np.array([[20.0, y, z] for y in np.linspace(-5, 5, 200) for z in np.linspace(-1, 1, 40)])
    img = RangeImage(wall)
    assert img.seen_through(np.array([[10.0, 0.0, 0.0]]))[0]  # in front of the wall: the beams passed it
    assert not img.seen_through(np.array([[30.0, 0.0, 0.0]]))[0]  # behind the wall: hidden, no evidence
    assert not img.seen_through(np.array([[0.0, 0.0, 20.0]]))[0]  # above every beam: no evidence


def test_beams_that_do_not_return_are_no_evidence_unless_told_how_far_they_went():
    """A real beam without a return may have met glass, dark paint or grazing asphalt: by default a block of
    pixels with no return says nothing of the points in it; ``no_return_m`` takes them as free that far."""
    y = np.linspace(-5, 5, 200)
    wall = np.array([[20.0, v, z] for v in y[np.abs(y) > 2.0] for z in np.linspace(-1, 1, 40)])  # a gap
    in_gap = np.array([[10.0, 0.0, 0.0]])
    assert not RangeImage(wall).seen_through(in_gap)[0]
    assert RangeImage(wall, RangeImageParams(no_return_m=100.0)).seen_through(in_gap)[0]
    assert RangeImage(wall).seen_through(np.array([[10.0, 1.75, 0.0]]))[0]  # before the wall: still free


def test_a_scan_tells_free_occupied_or_nothing_of_a_place():
    free, occupied = RangeImage(wall_at(20.0)).evidence(np.array([[10.0, 0, 0], [20.0, 0, 0], [30.0, 0, 0]]))
    assert free.tolist() == [True, False, False]  # in front of the wall
    assert occupied.tolist() == [False, True, False]  # on it; behind it, hidden: nothing


def _evidence_written_out(scan: RangeImage, points: np.ndarray):
    """A scan's evidence as one scan's test computes it, written out (the reference of the batch)."""
    i, j, r, rows, _ = _pixels(points, scan.p)
    ok = (i >= 0) & (i < rows) & (r < scan.p.max_range_m) & (r > 1.0)
    ok[ok] = scan.row_of[i[ok]] >= 0
    free, occupied = np.zeros(len(points), bool), np.zeros(len(points), bool)
    near, rk = scan.near[scan.row_of[i[ok]], j[ok]], r[ok]
    margin = scan.p.margin_m + scan.p.margin_per_m * rk
    free[ok] = near > rk + margin
    occupied[ok] = (near > 0) & (np.abs(near - rk) <= margin)
    return free, occupied


def test_a_batch_of_scans_tells_what_each_scan_tells_alone():
    rng = np.random.default_rng(3)
    low = wall_at(20.0)
    low[:, 2] -= 1.5  # its beams are other elevation rows than the first wall's
    scans = [RangeImage(wall_at(20.0)), RangeImage(low), RangeImage(np.zeros((0, 3))),
             RangeImage(wall_at(12.0) @ np.diag([1.0, -1.0, 1.0]))]
    box = ([-35, -8, -3], [35, 8, 2])
    points = [rng.uniform(*box, (n, 3)) for n in (500, 0, 300, 800)]
    points[1] = np.c_[rng.uniform(5, 40, 400), rng.uniform(-4, 4, 400), rng.uniform(-3, -1, 400)]
    points[0][:3] = [[10.0, 0, 0], [20.0, 0, 0], [30.0, 0, 0]]  # free, occupied, hidden
    points[3][:2] = [[6.0, 1.0, 0.0], [12.0, 1.0, 0.0]]  # before the last wall, on it
    batch = evidence_many(scans, points)
    assert [len(f) for f, _ in batch] == [500, 400, 300, 800]
    for (f, o), scan, p in zip(batch, scans, points):
        fa, oa = _evidence_written_out(scan, p)
        assert np.array_equal(f, fa) and np.array_equal(o, oa)
    free0, occupied0 = batch[0]
    assert free0[:3].tolist() == [True, False, False] and occupied0[:3].tolist() == [False, True, False]
    assert batch[1][0].any() and batch[1][1].any()  # the low wall's own beams
    assert batch[3][0][0] and batch[3][1][1] and not batch[2][0].any()  # each scan's own wall; none seen
    assert evidence_many([], []) == [] and len(evidence_many(scans[:1], [np.zeros((0, 3))])[0][0]) == 0
    with pytest.raises(ValueError, match="share their parameters"):
        evidence_many([scans[0], RangeImage(low, RangeImageParams(margin_m=1.0))], points[:2])
    with pytest.raises(ValueError, match="3 range images but 1 point sets"):
        evidence_many(scans[:3], points[:1])


def test_pixels_are_the_spherical_angles_of_each_point():
    pts = np.random.default_rng(4).normal(0.0, 20.0, (5000, 3))
    p = RangeImageParams()
    i, j, r, rows, cols = _pixels(pts, p)
    el = np.degrees(np.arcsin(pts[:, 2] / np.linalg.norm(pts, axis=1)))
    az = np.degrees(np.arctan2(pts[:, 1], pts[:, 0])) % 360.0
    assert np.array_equal(r, np.linalg.norm(pts, axis=1))
    assert np.array_equal(i, np.floor((el - p.elevation_deg[0]) / p.elevation_step_deg).astype(int))
    assert np.array_equal(j, np.floor(az / p.azimuth_step_deg).astype(int) % cols)
    assert (rows, cols) == (67, 900)
    # at the seam: a hair below azimuth 0 rounds to 360 degrees, the first column; -0 and +0 alike
    edge = np.array([[1.0, -1e-20, 0.0], [1.0, -0.0, 0.0], [1.0, 0.0, 0.0], [-1.0, -0.0, 0.0],
                     [0.0, -1.0, 0.0]])
    assert _pixels(edge, p)[1].tolist() == [0, 0, 0, 450, 675]
