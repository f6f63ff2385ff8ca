import numpy as np
import pytest

from dslam.core.geometry import se2_to_T
from dslam.place.radon import radon_operator, sinogram
from dslam.place.ring import Ring, phase_correlate, transform_image
from tests.helpers import box_scene, grid_seen_from

SCENE = box_scene(1)
RING = Ring()
MAP = RING.describe(grid_seen_from(SCENE, np.eye(4)))


def test_radon_of_a_point_is_a_sinusoid():
    img = np.zeros((40, 40), np.float32)
    img[20, 30] = 1.0  # pixel centre at x = 10.5, y = 0.5 from the image centre
    s = sinogram(img, 90)
    theta = np.pi * np.arange(90) / 90
    d = 10.5 * np.cos(theta) + 0.5 * np.sin(theta) + 20 - 0.5
    peak = (s * np.arange(40)).sum(axis=1) / s.sum(axis=1)
    assert np.allclose(peak, d, atol=1e-4)
    assert radon_operator(40, 90).shape == (90 * 40, 1600)
    with pytest.raises(ValueError, match="square"):
        sinogram(np.zeros((4, 5)), 8)


@pytest.mark.parametrize("seed", range(6))
def test_a_rotated_and_shifted_submap_matches_itself(seed):
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(-5, 5, 2) * (5 / np.sqrt(50))  # up to 5 m away
    yaw = rng.uniform(-np.pi, np.pi)
    query = RING.describe(grid_seen_from(SCENE, se2_to_T(x, y, yaw)))
    score, yaw_mod_pi = RING.correlate(query, MAP.spectrum_fft[:, None])
    assert score[0] > 0.9
    est, quality = RING.verify(query, MAP, yaw_mod_pi[0])
    err_yaw = np.rad2deg(abs((est[2] - yaw + np.pi) % (2 * np.pi) - np.pi))
    assert err_yaw < 3.0 and np.hypot(est[0] - x, est[1] - y) < 1.5 and quality > 0.5


def test_unrelated_places_do_not_match():
    scores, qualities = [], []
    for seed in range(10, 16):
        other = RING.describe(grid_seen_from(box_scene(seed), np.eye(4)))
        s, yaw = RING.correlate(other, MAP.spectrum_fft[:, None])
        scores.append(s[0])
        qualities.append(RING.verify(other, MAP, yaw[0])[1])
    assert max(scores) < 0.9 and max(qualities) < 0.3  # below the detector's thresholds


def test_phase_correlation_and_image_transform_agree():
    img = np.zeros((64, 64), np.float32)
    img[20:30, 35:40] = 1.0
    img[40:44, 10:25] = 0.5
    moved = transform_image(img, 0.0, 6.0, -4.0)
    (tx, ty), peak = phase_correlate(moved, img)
    assert np.allclose([tx, ty], [6.0, -4.0], atol=0.2) and peak > 0.5


def test_one_batch_of_targets_gives_each_target_s_own_relative_pose():
    rng = np.random.default_rng(7)
    poses = [se2_to_T(*rng.uniform(-3, 3, 2), rng.uniform(-np.pi, np.pi)) for _ in range(5)]
    targets = [RING.describe(grid_seen_from(box_scene(s % 2 + 1), T)) for s, T in enumerate(poses)]
    query = RING.describe(grid_seen_from(SCENE, se2_to_T(1.0, -2.0, 0.4)))
    yaws = rng.uniform(0, np.pi, len(targets))
    batch = RING.relative_poses(query, targets, yaws)
    assert len(batch) == len(targets) and RING.relative_poses(query, [], []) == []
    for (xyyaw, peak), target, yaw in zip(batch, targets, yaws):
        one, one_peak = RING.relative_pose(query, target, yaw)
        np.testing.assert_allclose(xyyaw, one, atol=1e-9)
        assert peak == pytest.approx(one_peak, abs=1e-6)


def test_the_spectrum_of_a_flipped_image_is_the_conjugate_times_the_phase_ramp():
    from dslam.place.ring import flip_phase, padded_fft

    img = np.random.default_rng(3).random((2, 12, 9)).astype(np.float32)  # a stack, not square
    np.testing.assert_allclose(padded_fft(img[:, ::-1, ::-1]), flip_phase((12, 9)) * np.conj(padded_fft(img)),
                               atol=1e-4)


def test_a_query_turned_by_more_than_half_a_turn_is_resolved_by_the_flipped_branch():
    for yaw in (2.5, -2.0):  # yaw mod pi alone would be off by pi
        query = RING.describe(grid_seen_from(SCENE, se2_to_T(1.5, -1.0, yaw)))
        (x, y, found), _ = RING.relative_pose(query, MAP, yaw % np.pi)
        assert abs((found - yaw + np.pi) % (2 * np.pi) - np.pi) < np.radians(3)
        assert np.hypot(x - 1.5, y + 1.0) < 1.5
