import numpy as np

from dslam.place.phase import aligned, block_mean, flip_phase, padded_fft, phase_correlate, transform_image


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
