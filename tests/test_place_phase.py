import numpy as np
import pytest

from dslam.place.phase import (
    aligned,
    aligned_many,
    block_mean,
    flip_phase,
    masked_ncc,
    padded_fft,
    phase_correlate,
    transform_image,
    transform_images,
)


def test_block_means_keep_the_image_centre():
    img = np.arange(36, dtype=np.float32).reshape(6, 6)
    assert np.allclose(block_mean(img, 2), [[3.5, 5.5, 7.5], [15.5, 17.5, 19.5], [27.5, 29.5, 31.5]])
    assert block_mean(np.ones((7, 9), np.float32), 2).shape == (3, 4)
    # a shift of 4 fine pixels is one of 2 coarse ones
    a = np.zeros((40, 40), np.float32)
    a[10:14, 22:30] = 1.0
    (tx, ty), _ = phase_correlate(block_mean(transform_image(a, 0.0, 4.0, -6.0), 2), block_mean(a, 2))
    assert np.allclose([tx, ty], [2.0, -3.0], atol=0.2)


def test_phase_correlation_and_image_transform_agree():
    img = np.zeros((64, 64), np.float32)
    img[20:30, 35:40] = 1.0
    img[40:44, 10:25] = 0.5
    moved = transform_image(img, 0.0, 6.0, -4.0)
    (tx, ty), peak = phase_correlate(moved, img)
    assert np.allclose([tx, ty], [6.0, -4.0], atol=0.2) and peak > 0.5


def test_aligned_images_correlate_fully_and_unrelated_ones_hardly():
    rng = np.random.default_rng(5)
    img = np.zeros((60, 60), np.float32)
    for _ in range(12):
        r, c = rng.integers(5, 50, 2)
        img[r : r + 6, c : c + 3] = rng.uniform(0.2, 1.0)
    moved = transform_image(img, 0.5, 3.0, -2.0)  # content moved by R(0.5) p + (3, -2) pixels
    back = transform_image(moved, -0.5, 0.0, 0.0)
    # moving the query by the inverse motion lines it up with the target (2 m cells: metres = 2 pixels)
    t = -np.array([[np.cos(-0.5), -np.sin(-0.5)], [np.sin(-0.5), np.cos(-0.5)]]) @ [3.0, -2.0]
    assert aligned(moved, img, np.array([2 * t[0], 2 * t[1], -0.5]), 2.0) > 0.8
    assert aligned(back, img, np.array([2 * t[0], 2 * t[1], 0.0]), 2.0) > 0.8
    assert aligned(moved, img, np.zeros(3), 2.0) < 0.3
    assert aligned(np.zeros_like(img), np.zeros_like(img), np.zeros(3), 1.0) == 0.0  # nothing to compare


def test_the_spectrum_of_a_flipped_image_is_the_conjugate_times_the_phase_ramp():
    img = np.random.default_rng(3).random((2, 12, 9)).astype(np.float32)  # a stack, not square
    np.testing.assert_allclose(padded_fft(img[:, ::-1, ::-1]), flip_phase((12, 9)) * np.conj(padded_fft(img)),
                               atol=1e-4)


def _scipy_move(img, yaw, tx, ty):
    """The move as it was made before dslam's own warp: scipy's bilinear affine transform."""
    from scipy.ndimage import affine_transform

    n = img.shape[0]
    c = np.array([n / 2 - 0.5, n / 2 - 0.5])
    M = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    offset = c - M @ (c + np.array([ty, tx]))
    return affine_transform(img, M, offset=offset, order=1, mode="constant", cval=0.0)


def test_a_stack_of_moves_is_scipys_affine_transform_bit_for_bit():
    rng = np.random.default_rng(7)
    for n in (9, 50, 100):
        img = rng.random((n, n)).astype(np.float32)
        img[rng.random((n, n)) < 0.3] = 0.0
        poses = np.c_[rng.uniform(-7, 7, 12), rng.uniform(-n, n, 12), rng.uniform(-n, n, 12)]
        # right angles put source points exactly on the image's edge: the sums' order decides the side
        poses[:4] = [[0.0, 0.0, 0.0], [np.pi / 2, 1.0, 0.0], [np.pi, 0.5, -2.0], [-np.pi / 2, 0.0, 3.0]]
        moved = transform_images(img, poses)
        assert moved.dtype == np.float32 and moved.shape == (12, n, n)
        for k, p in enumerate(poses):
            np.testing.assert_array_equal(moved[k], _scipy_move(img, *p))
            np.testing.assert_array_equal(transform_image(img, *p), moved[k])


def test_quarter_turns_and_half_pixel_shifts_in_bulk_match_scipy_bit_for_bit():
    """Where the offsets' last bit decides a pixel (source points on pixel edges): a batch's offsets must
    round as one pose's M @ v does."""
    rng = np.random.default_rng(12)
    for n in (4, 9, 10, 17):
        img = rng.random((n, n)).astype(np.float32) + 0.1
        k = rng.integers(-8, 9, 3000)
        poses = np.c_[k * np.pi / 4, rng.integers(-2 * n, 2 * n, (3000, 2)) / 2.0]
        poses[0] = [-5 * np.pi / 4, 2.5, 0.5]  # where an einsum's offset (one bit off) moves a pixel (n = 10)
        moved = transform_images(img, poses)
        for m, p in enumerate(poses):
            np.testing.assert_array_equal(moved[m], _scipy_move(img, *p))


def test_the_offsets_of_a_batch_round_as_one_pose_alone():
    from dslam.place.phase import _offsets

    rng = np.random.default_rng(13)
    yaw, t, c = rng.uniform(-7, 7, 20000), rng.uniform(-60, 60, (20000, 2)), np.array([49.5, 49.5])
    M = np.stack([np.stack([np.cos(yaw), -np.sin(yaw)], 1), np.stack([np.sin(yaw), np.cos(yaw)], 1)], 1)
    one_by_one = np.array([c - M[k] @ (c + t[k]) for k in range(len(t))])
    np.testing.assert_array_equal(_offsets(c, M, c + t), one_by_one)


def test_poses_must_be_a_stack_of_three():
    img = np.ones((8, 8), np.float32)
    assert transform_images(img, np.zeros((0, 3))).shape == (0, 8, 8)
    for bad in (np.zeros((3, 4)), np.zeros((2, 2, 3)), np.zeros(3)):
        with pytest.raises(ValueError, match=r"poses of shape \(m, 3\)"):
            transform_images(img, bad)


def test_moves_of_a_mostly_empty_image_skip_its_empty_parts_and_still_match_scipy():
    """Bird's-eye images are mostly 0 (unknown cells, outside the disk): the warp reads only where a
    source pixel is not 0, single pixels and edges of the image included."""
    from dslam.place.phase import _live

    rng = np.random.default_rng(11)
    for n in (25, 51, 100):
        blocks = rng.random((n // 4 + 1, n // 4 + 1)) < 0.15
        img = (np.kron(blocks, np.ones((4, 4)))[:n, :n] * rng.uniform(0.1, 1, (n, n))).astype(np.float32)
        img[rng.integers(0, n, 5), rng.integers(0, n, 5)] = 0.7  # lone pixels
        img[-1, rng.integers(0, n, 3)] = 0.4  # the last row and column
        img[rng.integers(0, n, 3), -1] = 0.9
        img[rng.integers(0, n, 4), rng.integers(0, n, 4)] = [1e-6, -0.3, -1e-7, 2e-4]  # tiny, negative
        assert _live(img).mean() < 0.8  # much of the image is skipped
        poses = np.c_[rng.uniform(-7, 7, 16), rng.uniform(-n / 3, n / 3, 16), rng.uniform(-n / 3, n / 3, 16)]
        poses[:3] = [[0.0, 0.0, 0.0], [np.pi / 2, 0.0, 0.0], [0.0, 0.5, 0.25]]
        moved = transform_images(img, poses)
        for k, p in enumerate(poses):
            np.testing.assert_array_equal(moved[k], _scipy_move(img, *p))


def test_aligned_many_is_the_correlation_of_each_pair_at_its_own_pose():
    rng = np.random.default_rng(8)
    q = rng.random((40, 40)).astype(np.float32)
    targets = [rng.random((40, 40)).astype(np.float32) for _ in range(5)]
    poses = np.c_[rng.uniform(-4, 4, 5), rng.uniform(-4, 4, 5), rng.uniform(-3, 3, 5)]
    expected = []
    for t, (x, y, yaw) in zip(targets, poses):  # written out: scipy's move, then the masked correlation
        moved = _scipy_move(q, yaw, x / 0.5, y / 0.5)
        valid = (moved > 0) | (t > 0)
        a, b = moved[valid] - moved[valid].mean(), t[valid] - t[valid].mean()
        expected.append(float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b))))
    np.testing.assert_allclose(aligned_many(q, targets, poses, 0.5), expected, rtol=0, atol=1e-6)
    np.testing.assert_allclose([aligned(q, t, p, 0.5) for t, p in zip(targets, poses)], expected, atol=1e-6)
    assert aligned_many(q, [], np.zeros((0, 3)), 0.5).shape == (0,)
    with pytest.raises(ValueError, match="square image"):
        transform_images(np.zeros((4, 6), np.float32), poses)


def test_the_correlation_is_over_the_pixels_either_image_holds():
    rng = np.random.default_rng(9)
    a = np.where(rng.random((6, 30, 30)) < 0.4, rng.random((6, 30, 30)), 0).astype(np.float32)
    b = np.where(rng.random((6, 30, 30)) < 0.4, rng.random((6, 30, 30)), 0).astype(np.float32)
    a[2, :5, :5] = b[2, :5, :5] = -0.5  # held by neither (not above 0): left out of both images
    a[3], b[3] = 0, 0
    a[3, 0, :4], b[3, 1, :5] = 1, 1  # 9 pixels held in all: too few
    expected = []
    for x, y in zip(a.astype(np.float64), b.astype(np.float64)):  # written out, centred, in float64
        valid = (x > 0) | (y > 0)
        u, v = x[valid] - x[valid].mean(), y[valid] - y[valid].mean()
        expected.append(u @ v / np.sqrt((u @ u) * (v @ v)) if valid.sum() >= 10 else 0.0)
    got = masked_ncc(a, b)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    assert got[3] == 0.0 and masked_ncc(a[3:4], b[3:4], min_pixels=9)[0] != 0.0
    assert masked_ncc(a[:1], a[:1])[0] == pytest.approx(1.0)  # an image with itself
    assert masked_ncc(np.zeros((0, 5, 5)), np.zeros((0, 5, 5))).shape == (0,)


def test_an_image_flat_over_the_pixels_scores_nothing():
    """A flat image has no structure to align (its variance is rounding alone): 0, never a score beyond
    [-1, 1] from dividing rounding by rounding."""
    c = np.arange(40) - 19.5
    disk = (c[:, None] ** 2 + c[None, :] ** 2 < 300).astype(np.float32)
    rng = np.random.default_rng(10)
    textured = np.where(disk > 0, rng.random((40, 40)), 0).astype(np.float32)
    for level in (0.3, 0.55, 3.3153618293505334, 7.3, 123.456):  # 3.31...: a rounding residue above 0
        flat = level * disk
        got = masked_ncc(np.stack([flat, flat, textured]), np.stack([flat, 0.9 * disk, flat]))
        assert got.tolist() == [0.0, 0.0, 0.0], level
