import numpy as np

from dslam.mapping.clusters import promote_by_cluster, voxel_clusters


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


def test_a_mostly_flagged_cluster_is_flagged_whole_and_the_others_stay():
    car, wall = _box((0, 0, 0)), _box((5, 0, 0), seed=2)
    flags = np.zeros(400, bool)
    flags[:120] = True  # 60 % of the car
    flags[200:220] = True  # 10 % of the wall
    out = promote_by_cluster(np.vstack([car, wall]), flags, 0.5, 0.5)
    assert out[:200].all() and np.array_equal(out[200:], flags[200:])
    assert not promote_by_cluster(car, np.zeros(200, bool), 0.5, 0.5).any()
