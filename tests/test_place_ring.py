import numpy as np
import pytest

from dslam.core.geometry import se2_to_T
from dslam.place.phase import block_mean
from dslam.place.radon import radon_operator, sinogram
from dslam.place.ring import Ring, RingParams, _poses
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


@pytest.mark.parametrize("seed", range(4))
def test_coarse_candidates_refine_to_the_full_resolution_pose(seed):
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(-4, 4, 2)
    yaw = rng.uniform(-np.pi, np.pi)
    query = RING.describe(grid_seen_from(SCENE, se2_to_T(x, y, yaw)))
    _, yaw_mod_pi = RING.correlate(query, MAP.spectrum_fft[:, None])
    (full, _), = RING.relative_poses(query, [MAP], yaw_mod_pi)
    (coarse, _), = _poses(block_mean(query.image, 2), [MAP.coarse(2)[1]], 2 * MAP.cell_m, yaw_mod_pi)
    assert RING.p.coarse_translation == 2 and coarse[2] == full[2]  # the same one of yaw and yaw + pi
    assert np.hypot(*(coarse[:2] - full[:2])) < 2.0  # within a coarse cell (2 m)
    candidate, = RING.candidate_poses(query, [MAP], yaw_mod_pi, 0.3)
    assert np.allclose(candidate, full, atol=1e-6)
    fine = Ring(RingParams(coarse_translation=1))  # every match at full resolution, as before
    assert np.allclose(fine.candidate_poses(query, [MAP], yaw_mod_pi, 0.3)[0], full)


def test_images_whose_side_the_coarsening_does_not_divide_are_posed_at_full_resolution():
    odd = Ring(RingParams(coarse_translation=4))  # 4 x 4 blocks of 99 pixels: the centre 1.5 pixels off
    grid = grid_seen_from(SCENE, np.eye(4))
    target = odd.describe(type(grid)(grid.heights[:99, :99], grid.free[:99, :99], grid.cell_m))
    moved = grid_seen_from(SCENE, se2_to_T(1.5, -2.0, 3.0))
    query = odd.describe(type(moved)(moved.heights[:99, :99], moved.free[:99, :99], moved.cell_m))
    assert query.image.shape == (99, 99)  # turned about that centre a coarse pose is 3-4 m off: dropped
    _, yaw = odd.correlate(query, target.spectrum_fft[:, None])
    (full, _), = odd.relative_poses(query, [target], yaw)
    assert np.allclose(odd.candidate_poses(query, [target], yaw, 0.3)[0], full)


def test_only_matches_near_the_threshold_at_their_coarse_pose_are_refined(monkeypatch):
    refined = []
    ring = Ring()
    original = ring.refine_pose
    monkeypatch.setattr(ring, "refine_pose", lambda *a: refined.append(1) or original(*a))
    query = ring.describe(grid_seen_from(SCENE, se2_to_T(2.0, -1.0, 0.4)))
    other = ring.describe(grid_seen_from(box_scene(11), np.eye(4)))
    _, (yaw_q,) = ring.correlate(query, MAP.spectrum_fft[:, None])
    _, (yaw_o,) = ring.correlate(other, MAP.spectrum_fft[:, None])
    assert ring.candidate_poses(other, [MAP], [yaw_o], 0.3) == [None] and refined == []  # failed, not refined
    (pose,) = ring.candidate_poses(query, [MAP], [yaw_q], 0.3)
    assert refined == [1] and np.allclose(pose, ring.relative_poses(query, [MAP], [yaw_q])[0][0], atol=1e-6)


def test_the_coarse_gate_spares_unrelated_matches_the_full_resolution_test(monkeypatch):
    import dslam.place.ring as ring_module

    scored = []  # one entry per full-resolution image pair aligned
    gated, open_ = Ring(), Ring(RingParams(coarse_gate_margin=None))
    original = ring_module.aligned_many

    def spy(query_image, targets, *a):
        scored.extend([1] * len(targets) if query_image.shape == MAP.image.shape else [])
        return original(query_image, targets, *a)

    monkeypatch.setattr(ring_module, "aligned_many", spy)
    other = gated.describe(grid_seen_from(box_scene(11), np.eye(4)))
    query = gated.describe(grid_seen_from(SCENE, se2_to_T(2.0, -1.0, 0.4)))
    _, (yaw_o,) = gated.correlate(other, MAP.spectrum_fft[:, None])
    _, (yaw_q,) = gated.correlate(query, MAP.spectrum_fft[:, None])
    assert gated.candidate_poses(other, [MAP], [yaw_o], 0.3) == [None] and scored == []  # coarse test alone
    assert open_.candidate_poses(other, [MAP], [yaw_o], 0.3) == [None] and scored == [1]  # full-res test
    # the true match passes the gate and is posed as without it
    np.testing.assert_allclose(gated.candidate_poses(query, [MAP], [yaw_q], 0.3)[0],
                               open_.candidate_poses(query, [MAP], [yaw_q], 0.3)[0])
    # its coarse images aligned at the coarse pose (in coarse pixels of 2 m) correlate by 0.75: posed in
    # fine pixels they would be 1.5-3 m off and fall short
    strict = Ring(RingParams(coarse_gate_margin=0.55))  # 0.3 - 0.1 + 0.55
    assert strict.candidate_poses(query, [MAP], [yaw_q], 0.3)[0] is not None


def test_unrelated_places_do_not_match():
    scores, qualities = [], []
    for seed in range(10, 16):
        other = RING.describe(grid_seen_from(box_scene(seed), np.eye(4)))
        s, yaw = RING.correlate(other, MAP.spectrum_fft[:, None])
        scores.append(s[0])
        qualities.append(RING.verify(other, MAP, yaw[0])[1])
    assert max(scores) < 0.9 and max(qualities) < 0.3  # below the detector's thresholds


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


def test_a_query_turned_by_more_than_half_a_turn_is_resolved_by_the_flipped_branch():
    for yaw in (2.5, -2.0):  # yaw mod pi alone would be off by pi
        query = RING.describe(grid_seen_from(SCENE, se2_to_T(1.5, -1.0, yaw)))
        (x, y, found), _ = RING.relative_pose(query, MAP, yaw % np.pi)
        assert abs((found - yaw + np.pi) % (2 * np.pi) - np.pi) < np.radians(3)
        assert np.hypot(x - 1.5, y + 1.0) < 1.5



def test_a_batch_of_candidates_is_posed_and_gated_as_each_one_alone():
    # unrelated places and the query's own place, interleaved: the gate keeps some and drops others
    targets = [RING.describe(grid_seen_from(box_scene(s), T)) for s, T in
               ((11, np.eye(4)), (1, np.eye(4)), (12, np.eye(4)), (1, se2_to_T(1.5, 0.5, 0.2)))]
    query = RING.describe(grid_seen_from(SCENE, se2_to_T(2.0, -1.0, 0.4)))
    yaws = [float(RING.correlate(query, t.spectrum_fft[:, None])[1][0]) for t in targets]
    batch = RING.candidate_poses(query, targets, yaws, 0.3)
    alone = [RING.candidate_poses(query, [t], [y], 0.3)[0] for t, y in zip(targets, yaws)]
    kept = [p is not None for p in batch]
    assert kept == [p is not None for p in alone] and any(kept) and not all(kept)
    for p, q in zip(batch, alone):
        if p is not None:
            np.testing.assert_array_equal(p, q)
