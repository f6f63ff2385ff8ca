"""Parked cars come and go between visits, and their points are labelled CHANGED (dslam.sim.parking)."""

import numpy as np

from dslam.core.frame import PointLabel
from dslam.core.geometry import transform_points
from dslam.datasets.sim import SimDataset
from dslam.sim.params import SensorParams, TrafficParams
from dslam.sim.parking import timeline
from tests.helpers import TINY_WORLD, loop_trajectory


def _slots(k=200):
    rng = np.random.default_rng(0)
    return rng.uniform(-50, 50, (k, 3)), rng.uniform(-np.pi, np.pi, k), np.full(k, 9)


def test_without_a_stay_nobody_leaves_and_with_one_cars_leave_and_others_take_their_slots():
    centre, yaw, paint = _slots()
    still = timeline(centre, yaw, paint, None, 0.5, 1.0, seed=1)
    assert still.permanent(1e9).all()
    cars = timeline(centre, yaw, paint, 60.0, 0.5, 1.0, seed=1)
    first, later = cars.take(np.isinf(cars.arrive)), cars.take(np.isfinite(cars.arrive))
    assert len(first) == 200 and 60 < len(later) < 140  # about half the slots refilled
    assert 0.5 * 3600 < np.median(first.leave) < 1.0 * 3600  # exponential, mean an hour: median ln 2 hours
    assert np.all(later.arrive > 0) and np.all(later.leave > later.arrive)
    # a car that takes a slot parks within 1 m of where the one before it stood
    gap = np.linalg.norm(later.centre[:, None] - first.centre[None], axis=2).min(1)
    assert gap.max() <= 1.0 + 1e-9 and gap.max() > 0.1
    again = timeline(centre, yaw, paint, 60.0, 0.5, 1.0, seed=1)
    assert np.array_equal(again.leave, cars.leave)  # deterministic from the seed


def test_a_parked_car_seen_on_the_first_pass_is_gone_on_the_later_one():
    n = 160  # two laps of a 40 m circle, the second ten minutes after the first
    T = loop_trajectory(n, 40.0, laps=2.0)
    times = np.r_[np.arange(n // 2) * 0.1, 600.0 + np.arange(n // 2) * 0.1]
    world = TINY_WORLD.model_copy(update={"parking_stay_mean_min": 5.0, "parking_refill_probability": 0.0,
                                          "parked_car_probability": 0.9})
    ds = SimDataset(T, times, world, TrafficParams(), SensorParams(beams=32, azimuth_steps=1024),
                    traffic_enabled=False)
    cars = ds.world.parked
    gone = np.flatnonzero((cars.arrive <= 0) & (cars.leave > 10.0) & (cars.leave < 600.0))
    assert len(gone) > 0
    c = cars.centre[gone[0]]
    gt = ds.gt_poses
    i = int(np.argmin(np.linalg.norm(gt[: n // 2, :2, 3] - c[:2], axis=1)))  # nearest on the first lap
    near = []
    for j in (i, i + n // 2):  # the same place on both laps
        f = ds.frame(j)
        p = transform_points(gt[j], f.points)
        close = np.linalg.norm(p[:, :2] - c[:2], axis=1) < 2.5
        near.append(f.labels[close])
    assert (near[0] == PointLabel.CHANGED).sum() > 20
    assert not (near[1] == PointLabel.CHANGED).any()
    # the static city does not hold the car: where it stood, the later scan sees only the ground
    assert len(near[1]) < len(near[0])
