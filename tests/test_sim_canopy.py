"""The two canopy models (dslam.sim.canopy): a fresh depth per scan, or leaves frozen in the world."""

import numpy as np
import pytest

from dslam.sim.canopy import CUT_MEANS, _hash, _unit, frozen_depth, per_scan_depth


def _beams(n, seed=0, oblique=True):
    rng = np.random.default_rng(seed)
    entry = rng.uniform(-40.0, 40.0, (n, 3))
    d = rng.standard_normal((n, 3)) if oblique else np.tile([1.0, 0.0, 0.0], (n, 1))
    return entry, d / np.linalg.norm(d, axis=1)[:, None]


@pytest.mark.parametrize("oblique", [False, True])
@pytest.mark.parametrize("leaf", [0.1, 0.07])
def test_frozen_depths_are_an_exponential_free_path_cut_at_three_means(oblique, leaf):
    entry, d = _beams(60_000, oblique=oblique)
    mean = np.where(np.arange(len(d)) % 3 == 0, 0.3, 1.0)  # hedges and crowns in one batch
    z = frozen_depth(entry, d, mean, leaf)
    ref = per_scan_depth(mean, np.random.default_rng(1))
    assert z.min() >= 0.0 and np.all(z <= CUT_MEANS * mean + 1e-12)
    for m in (0.3, 1.0):  # the same free path as the per-scan draw, in every direction
        mine = mean == m
        assert np.median(z[mine]) == pytest.approx(np.median(ref[mine]), rel=0.05)
        assert np.mean(z[mine]) == pytest.approx(m * (1.0 - np.exp(-CUT_MEANS)), rel=0.03)
        assert np.mean(z[mine] >= CUT_MEANS * m - 1e-9) == pytest.approx(np.exp(-CUT_MEANS), abs=0.006)


def test_slanted_beams_go_as_deep_as_beams_along_an_axis():
    n = 60_000
    entry = np.random.default_rng(4).uniform(-100.0, 100.0, (n, 3))
    means = []
    for az in (0.0, 20.0, 45.0):
        a = np.deg2rad(az)
        d = np.tile([np.cos(a) * np.cos(0.6), np.sin(a) * np.cos(0.6), np.sin(0.6)], (n, 1))
        means.append(frozen_depth(entry, d, np.full(n, 1.0), 0.1).mean())
    assert max(means) / min(means) < 1.03  # uncorrected for revisited voxels: 7 % apart


def test_frozen_leaves_stay_put_while_fresh_draws_change():
    entry, d = _beams(5_000)
    mean = np.full(len(d), 1.0)
    a = frozen_depth(entry, d, mean, 0.1)
    assert np.array_equal(a, frozen_depth(entry, d, mean, 0.1))  # the same beams: the same leaves
    order = np.random.default_rng(2).permutation(len(d))  # each beam on its own, whatever the batch
    assert np.array_equal(a[order], frozen_depth(entry[order], d[order], mean[order], 0.1))
    rng = np.random.default_rng(3)
    assert not np.allclose(per_scan_depth(mean, rng), per_scan_depth(mean, rng))


def test_nearby_beams_meet_the_same_leaf_and_distant_ones_do_not():
    entry, d = _beams(5_000)
    mean = np.full(len(d), 1.0)
    a = frozen_depth(entry, d, mean, 0.1)
    side = np.cross(d, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side, axis=1)[:, None]
    near = frozen_depth(entry + 0.005 * side, d, mean, 0.1)  # half a centimetre over
    far = frozen_depth(entry + 0.5 * side, d, mean, 0.1)  # five leaves over
    same = lambda b: np.mean(np.abs(a - b) < 1e-9)  # noqa: E731
    assert same(near) > 0.8 and same(far) < 0.1
    # and their depths are unrelated: as correlated as two independent draws
    assert abs(np.corrcoef(a, far)[0, 1]) < 0.05 and np.corrcoef(a, near)[0, 1] > 0.8


def test_the_leaf_field_has_no_sign_symmetry_and_no_lattice():
    g = np.arange(-40.0, 40.0)
    x, y, z = (c.ravel().copy() for c in np.meshgrid(g, g, g, indexing="ij"))
    h = _hash([x, y, z])
    assert len(np.unique(h)) > 0.999 * len(h)  # a mirror through the origin shares no hashes
    assert np.mean(h == _hash([x, -y, -z])) < 1e-3
    u = _unit(h.copy()).reshape(80, 80, 80)
    for axis in range(3):  # neighbouring voxels draw independently
        r = np.corrcoef(u.take(range(79), axis).ravel(), u.take(range(1, 80), axis).ravel())[0, 1]
        assert abs(r) < 0.01


def test_no_porous_beam_no_depth():
    assert frozen_depth(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), 0.1).shape == (0,)
