"""The numpy raster operations of grid merging give scipy.ndimage's results exactly."""

import numpy as np
import pytest
import scipy.fft
from scipy.ndimage import affine_transform, binary_dilation, distance_transform_cdt

from dslam.merge.raster import dilate3, resample_nearest, taxicab_distance
from dslam.merge.smm import fast_fft_length


@pytest.mark.parametrize("seed", range(6))
def test_resample_nearest_is_scipys_order_0(seed):
    rng = np.random.default_rng(seed)
    for k in range(40):
        src = rng.integers(0, 3, size=tuple(rng.integers(5, 40, 2))).astype(np.int8)
        th = 0.0 if k % 3 == 0 else rng.uniform(-np.pi, np.pi)
        M = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        off = rng.uniform(-20, 20, 2)
        off = np.round(off) + 0.5 * (k % 2)  # whole and half cells: the rounding and the edges
        shape = tuple(int(n) for n in rng.integers(5, 50, 2))
        want = affine_transform(src, M, offset=off, output_shape=shape, order=0, mode="constant", cval=7)
        np.testing.assert_array_equal(resample_nearest(src, M, off, shape, 7), want)


def test_taxicab_distance_is_scipys_chamfer():
    rng = np.random.default_rng(1)
    for density in (0.001, 0.02, 0.3):
        background = rng.random((45, 60)) >= density
        background[rng.integers(45), rng.integers(60)] = False
        np.testing.assert_array_equal(taxicab_distance(background),
                                      distance_transform_cdt(background, metric="taxicab"))


def test_dilate3_is_binary_dilation_with_a_square():
    mask = np.random.default_rng(2).random((30, 25)) < 0.05
    mask[0, 0] = mask[-1, -1] = True  # the edges
    np.testing.assert_array_equal(dilate3(mask), binary_dilation(mask, np.ones((3, 3), bool)))


def test_fast_fft_length_is_the_next_5_smooth_number():
    assert [fast_fft_length(n) for n in range(1, 3000)] == [scipy.fft.next_fast_len(n, real=True)
                                                           for n in range(1, 3000)]
