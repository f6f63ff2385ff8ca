import numpy as np
import pytest

from dslam.mapping.clusters import Neighbourhood, vote_by_cluster, voxel_clusters
from tests import helpers


def _box(centre, side=1.0, n=200, seed=0):
    return np.asarray(centre, float) + np.random.default_rng(seed).uniform(-side / 2, side / 2, (n, 3))


def test_touching_voxels_make_one_cluster_and_a_gap_makes_two():
    a, b = _box((0, 0, 0)), _box((3, 0, 0), seed=1)  # 2 m apart: no voxel of 0.5 m touches
    cluster, n = voxel_clusters(np.vstack([a, b]), 0.5)
    assert n == 2 and len(set(cluster[:200])) == 1 and len(set(cluster[200:])) == 1
    assert cluster[0] != cluster[200]
    corner = np.array([[0.1, 0.1, 0.1], [0.6, 0.6, 0.6]])  # voxels touching at a corner only
    assert voxel_clusters(corner, 0.5)[1] == 1
    assert voxel_clusters(np.array([[0.1, 0.1, 0.1], [1.1, 0.1, 0.1]]), 0.5)[1] == 2  # a voxel between
    # voxels (0, 3, 0) and (1, 0, 0): the next key after the first's row end, never a neighbour
    assert voxel_clusters(np.array([[0.1, 1.6, 0.1], [0.6, 0.1, 0.1]]), 0.5)[1] == 2
    empty, n = voxel_clusters(np.zeros((0, 3)), 0.5)
    assert n == 0 and len(empty) == 0


def _votes(n, free, occupied):
    return np.full(n, free, np.int32), np.full(n, occupied, np.int32)


def test_a_cluster_is_judged_by_all_its_votes():
    """A car seen free 3 times for each time occupied is dynamic whole, even its points without a flag of
    their own; a hedge seen free once for every 9 times occupied is static whole, its flagged points
    cleared; a crown in between keeps its points' own flags."""
    car, hedge, crown = _box((0, 0, 0)), _box((5, 0, 0), seed=2), _box((10, 0, 0), seed=3)
    pts = np.vstack([car, hedge, crown])
    free, occupied = (np.concatenate(v) for v in zip(_votes(200, 3, 1), _votes(200, 1, 9), _votes(200, 1, 2)))
    flags = np.zeros(600, bool)
    flags[:20] = flags[200:260] = flags[400:450] = True
    out = vote_by_cluster(pts, flags, free, occupied, 0.5, 0.4, 0.25)
    assert out[:200].all()  # 75 % free > 40 %
    assert not out[200:400].any()  # 10 % free < 25 %
    assert np.array_equal(out[400:], flags[400:])  # 33 % free: between
    kept = vote_by_cluster(pts, flags, free, occupied, 0.5, 0.4, None)  # no static vote
    assert np.array_equal(kept[200:400], flags[200:400])
    # a cluster without any vote keeps its flags (none), whatever the shares
    none = vote_by_cluster(car, np.zeros(200, bool), *_votes(200, 0, 0), 0.5, 0.0, 0.0)
    assert not none.any()
    assert len(vote_by_cluster(np.zeros((0, 3)), np.zeros(0, bool), *_votes(0, 0, 0), 0.5, 0.4, 0.25)) == 0


def test_low_points_follow_most_of_the_tested_points_around_them():
    car, wall = _box((0, 0, 0.8)), _box((5, 0, 0.8), seed=2)
    tested = np.vstack([car, wall])
    flags = np.r_[np.ones(200, bool), np.zeros(200, bool)]
    flags[:40] = False  # 80 % of the car
    low = np.array([[0.0, 0.0, 0.15], [5.0, 0.0, 0.15], [20.0, 0.0, 0.15]])  # under the car, the wall, alone
    around = Neighbourhood(low, tested, 0.75)  # found once, asked of every set of flags
    assert around.follow(flags).tolist() == [True, False, False]
    assert not around.follow(np.zeros(400, bool)).any()
    assert around.follow(~flags).tolist() == [False, True, False]  # the wall's now
    assert len(Neighbourhood(np.zeros((0, 3)), tested, 0.75).follow(flags)) == 0
    assert not Neighbourhood(low, np.zeros((0, 3)), 0.75).follow(np.zeros(0, bool)).any()
    with pytest.raises(ValueError, match="399 flags for 400 neighbours"):
        around.follow(flags[1:])


def test_the_shares_and_the_majority_are_strict():
    """A cluster exactly at the dynamic share is not dynamic whole, one exactly at the static share not
    static whole; a low point with as many flagged neighbours as unflagged stays."""
    box = _box((0, 0, 0))
    flags = np.zeros(200, bool)
    flags[:10] = True
    at_dynamic = vote_by_cluster(box, flags, *_votes(200, 2, 3), 0.5, 0.4, 0.25)  # 2 / 5 = 0.4 free
    assert np.array_equal(at_dynamic, flags)
    at_static = vote_by_cluster(box, flags, *_votes(200, 1, 3), 0.5, 0.4, 0.25)  # 1 / 4 = 0.25 free
    assert np.array_equal(at_static, flags)
    four = np.array([[0.1, 0, 0], [-0.1, 0, 0], [0, 0.1, 0], [0, -0.1, 0]])
    around = Neighbourhood(np.zeros((1, 3)), four, 0.5)
    assert not around.follow(np.array([True, True, False, False]))[0]
    assert around.follow(np.array([True, True, True, False]))[0]


def test_a_static_cluster_leaves_a_big_enough_group_of_flagged_points_alone():
    """A car driving past a parked one joins its cluster, whose votes are mostly occupied: the static
    vote clears the car's own flags, unless its flagged points, touching one another, are at least
    keep_points (60 are kept at 60, not at 61); flagged leaves a metre apart are cleared at 0.5 m voxels,
    where they do not touch, and kept at 1 m, where they do."""
    pts, flags, free, occupied = helpers.car_past_a_parked_one()
    assert voxel_clusters(pts[:460], 0.5)[1] == 1  # the car and the parked car, one cluster
    assert not vote_by_cluster(pts, flags, free, occupied, 0.5, 0.5, 0.2).any()  # all cleared
    for keep in (10, 60):
        kept = vote_by_cluster(pts, flags, free, occupied, 0.5, 0.5, 0.2, keep_points=keep)
        assert kept[400:460].all() and not kept[:400].any() and not kept[460:].any()
    assert not vote_by_cluster(pts, flags, free, occupied, 0.5, 0.5, 0.2, keep_points=61).any()
    coarse = vote_by_cluster(pts, flags, free, occupied, 1.0, 0.5, 0.2, keep_points=10)
    assert coarse[400:460].all() and coarse[-18:].all() and not coarse[:400].any()
    assert np.array_equal(vote_by_cluster(pts, flags, free, occupied, 0.5, 0.5, None, keep_points=40), flags)
