from pathlib import Path

import numpy as np
import pytest

from dslam.core.geometry import make_T
from dslam.frontend.keyframes import KeyframeSelector
from dslam.frontend.submaps import height_grid
from dslam.grids.ground import height_over, local_ground
from dslam.grids.heightgrid import GridParams
from dslam.mapping.dynamic import MotionFilter, MotionFilterParams
from dslam.mapping.rangeimage import RangeImage, RangeImageParams, _pixels, evidence_many
from tests.helpers import box_mesh, scan_meshes, street_scene


def _drive(frames=40, params: MotionFilterParams | None = None):
    """Sensor drives +x at 1 m a frame past a parked car (which hides part of the wall at first); a car
    comes the other way at 1.5 m a frame in the other lane."""
    static = street_scene() + [box_mesh((14, 8, -1.0), (4.5, 2.0, 1.6))]  # the parked car
    sel, mf, done = KeyframeSelector(), MotionFilter(params or MotionFilterParams()), []
    for i in range(frames):
        T = make_T(np.eye(3), np.array([float(i), 0.0, 0.0]))
        car = box_mesh((45 - 1.5 * i, 4.0, -0.75), (4.5, 2.0, 1.5))  # 0.25 m clear of the road
        pts, labels = scan_meshes(static, [car], T)
        done += mf.add_scan(i, T, pts)
        kf = sel.offer(i, 0.1 * i, T, pts, labels)
        if kf is not None:
            grid, stacked = height_grid(sel.keyframes, GridParams())
            mf.add_keyframe(kf, height_over(local_ground(stacked, grid), grid, kf.cloud))
    return done + mf.finish()


def test_the_moving_car_is_removed_and_static_surfaces_kept():
    kfs = _drive()
    lab = np.concatenate([k.labels for k in kfs])
    dyn = np.concatenate([k.dynamic for k in kfs])
    assert (lab == 1).sum() > 100
    assert dyn[lab == 1].mean() >= 0.97
    assert dyn[lab == 0].mean() < 0.005


def test_the_points_of_a_car_without_evidence_of_their_own_go_with_the_car():
    """The car's roof seen from 25-45 m has sky behind it, and beams without a return are no evidence of
    free space (range_image.no_return_m: null): alone, those roof points stay (90 % of the car removed);
    the cluster they touch is mostly dynamic, so they go with it."""
    alone, with_clusters = _drive(params=MotionFilterParams(cluster_m=None)), _drive()
    lab = np.concatenate([k.labels for k in alone])
    dyn = np.concatenate([k.dynamic for k in alone])
    clustered = np.concatenate([k.dynamic for k in with_clusters])
    assert dyn[lab == 1].mean() < 0.93 and clustered[lab == 1].mean() > dyn[lab == 1].mean() + 0.05
    # No static surface loses a point more. The few static points the clusters add are keyframe voxels
    # (0.5 m) straddling the car's underside and the road, labelled by their first point: each lies
    # within a voxel of the car's box at that frame (centre x 45 - 1.5 i, y 4, bottom 0.23 m up).
    for a, c in zip(alone, with_clusters):
        extra = c.cloud[(c.labels == 0) & c.dynamic & ~a.dynamic] + c.T_odom_lidar[:3, 3]
        near_car = ((np.abs(extra[:, 0] - (45 - 1.5 * c.frame_index)) < 2.25 + 0.5)
                    & (np.abs(extra[:, 1] - 4.0) < 1.0 + 0.5) & (extra[:, 2] < -1.5 + 0.5))
        assert near_car.all(), extra[~near_car]


def test_the_low_edge_of_a_car_goes_with_the_car_and_the_road_stays():
    """A car's points, tested, are seen free; its low edge (0.15 m over the local ground, under the
    0.2 m guard, untested) goes with them, as long as it stands over ``follow_above_m`` (0.1 m): the road
    under the car (0.05 m) stays, and so does a low point with no tested point around it."""
    from types import SimpleNamespace

    car = np.array([[20.0, y, z] for y in np.linspace(-1, 1, 7) for z in np.linspace(-0.5, 0.5, 4)])
    low = np.array([[20.0, 0.0, -0.7], [20.0, 0.3, -0.8], [20.0, 4.0, -0.7]])  # edge, road, alone
    heights = np.r_[np.linspace(0.4, 1.4, len(car)), 0.15, 0.05, 0.15]

    def decide(params):
        mf = MotionFilter(params)
        kf = SimpleNamespace(frame_index=0, T_odom_lidar=np.eye(4), cloud=np.vstack([car, low]), dynamic=None)
        mf.add_keyframe(kf, heights)
        for i in range(3):
            mf.add_scan(2 * (i + 1), np.eye(4), _wall_at(30.0))
        return mf.finish()[0].dynamic

    dyn = decide(MotionFilterParams())
    assert dyn[:len(car)].all() and dyn[len(car):].tolist() == [True, False, False]
    assert not decide(MotionFilterParams(follow_above_m=None))[len(car):].any()


def test_a_keyframe_is_judged_by_its_clusters_votes_and_its_followers_by_the_judged_points():
    """judge: a car whose points are mostly unflagged (no votes of their own) but whose votes are mostly
    free goes whole, and its low point with it (followers take the cluster's verdict, not the points' own
    flags); a crown whose few flagged leaves are outvoted by its occupied votes stays whole."""
    from dslam.mapping.dynamic import Evidence, judge

    rng = np.random.default_rng(0)
    car = rng.uniform(-0.5, 0.5, (40, 3)) + (10.0, 0.0, 1.0)
    crown = rng.uniform(-0.5, 0.5, (40, 3)) + (20.0, 0.0, 4.0)
    low = np.array([[10.0, 0.0, 0.35]])
    cloud = np.vstack([car, crown, low])
    free, occupied = np.zeros(80, np.int32), np.zeros((80, 1), np.uint8)
    free[:10] = 5  # a quarter of the car flagged, on every free vote there is
    free[40:50], occupied[40:50] = 2, 1  # a quarter of the crown flagged, each by one vote
    occupied[50:80] = 3
    ev = Evidence(np.arange(80), free, occupied, np.array([10]), np.array([80]))
    dyn = judge(cloud, ev, MotionFilterParams())
    assert dyn[:40].all() and dyn[80] and not dyn[40:80].any()
    own = judge(cloud, ev, MotionFilterParams(cluster_m=None))  # the points' own flags alone
    assert own[:10].all() and not own[10:40].any() and own[40:50].all() and not own[80]


def test_only_the_farther_scans_count_as_seeing_a_place_occupied():
    """A car pacing the robot is seen occupied by the scans 2 and 4 frames away (it has hardly moved) and
    free by those 6 to 20 away: dynamic when only scans from occupied_min_gap_frames (6) count as
    occupied, static when every scan does (2). A crown seen occupied by the farther scans stays."""
    from dslam.mapping.dynamic import Evidence, judge

    rng = np.random.default_rng(1)
    cloud = np.vstack([rng.uniform(-0.5, 0.5, (30, 3)) + (10.0, 3.0, 1.0),
                       rng.uniform(-0.5, 0.5, (30, 3)) + (20.0, 0.0, 4.0)])
    gaps = np.array([2, 4, 6, 8, 10, 20])
    occupied = np.zeros((60, len(gaps)), np.uint8)
    occupied[:30, :2] = 2  # the car: before and after the keyframe, 2 and 4 frames away
    occupied[30:, 2:] = 2  # the crown: every farther scan
    free = np.r_[np.full(30, 2), np.full(30, 1)].astype(np.int32)
    ev = Evidence(np.arange(60), free, occupied, gaps, np.zeros(0, np.int64))
    assert ev.occupied(6).tolist() == [0] * 30 + [8] * 30 and ev.occupied(2)[0] == 4
    dyn = judge(cloud, ev, MotionFilterParams(occupied_min_gap_frames=6))
    assert dyn[:30].all() and not dyn[30:].any()
    assert not judge(cloud, ev, MotionFilterParams(occupied_min_gap_frames=2)).any()


def test_the_filter_records_each_scans_occupied_vote_by_its_gap():
    """A wall point of keyframe 0, seen at its place by the scans of frames 2, 4 and 6: one occupied vote
    in each of those gaps' columns; a point in front of the wall is seen free by all three."""
    from types import SimpleNamespace

    seen = []
    mf = MotionFilter(MotionFilterParams(), on_evidence=lambda kf, ev: seen.append(ev))
    kf = SimpleNamespace(frame_index=0, T_odom_lidar=np.eye(4), cloud=np.array([[30.0, 0, 0], [20.0, 0, 0]]),
                         dynamic=None)
    mf.add_keyframe(kf, None)
    for i in (2, 4, 6):
        mf.add_scan(i, np.eye(4), _wall_at(30.0))
    mf.finish()
    ev = seen[0]
    assert ev.gaps.tolist() == [2, 4, 6] and ev.occupied_by_gap.tolist() == [[1, 1, 1], [0, 0, 0]]
    assert ev.free.tolist() == [0, 3] and ev.occupied(4).tolist() == [2, 0]


def test_a_newly_visible_wall_is_not_called_dynamic():
    """Wall points behind the parked car appear only once the sensor has passed it: still static."""
    kfs = _drive()
    late = [k for k in kfs if k.frame_index >= 16]
    wall = np.concatenate([(k.cloud[:, 1] + k.T_odom_lidar[1, 3] > 11.5)
                           & (np.abs(k.cloud[:, 0] + k.T_odom_lidar[0, 3] - 14) < 2.5)
                           for k in late])
    dyn = np.concatenate([k.dynamic for k in late])
    assert wall.sum() > 20 and not dyn[wall].any()


def test_range_image_sees_through_free_space_only():
    wall = np.array([[20.0, y, z] for y in np.linspace(-5, 5, 200) for z in np.linspace(-1, 1, 40)])
    img = RangeImage(wall)
    assert img.seen_through(np.array([[10.0, 0.0, 0.0]]))[0]  # in front of the wall: the beams passed it
    assert not img.seen_through(np.array([[30.0, 0.0, 0.0]]))[0]  # behind the wall: hidden, no evidence
    assert not img.seen_through(np.array([[0.0, 0.0, 20.0]]))[0]  # above every beam: no evidence


def test_beams_that_do_not_return_are_no_evidence_unless_told_how_far_they_went():
    """A real beam without a return may have met glass, dark paint or grazing asphalt: by default a block of
    pixels with no return says nothing of the points in it; ``no_return_m`` takes them as free that far."""
    from dslam.mapping.rangeimage import RangeImageParams

    y = np.linspace(-5, 5, 200)
    wall = np.array([[20.0, v, z] for v in y[np.abs(y) > 2.0] for z in np.linspace(-1, 1, 40)])  # a gap
    in_gap = np.array([[10.0, 0.0, 0.0]])
    assert not RangeImage(wall).seen_through(in_gap)[0]
    assert RangeImage(wall, RangeImageParams(no_return_m=100.0)).seen_through(in_gap)[0]
    assert RangeImage(wall).seen_through(np.array([[10.0, 1.75, 0.0]]))[0]  # before the wall: still free


def _wall_at(x: float) -> np.ndarray:
    return np.array([[x, y, z] for y in np.linspace(-5, 5, 200) for z in np.linspace(-1, 1, 40)])


def test_a_scan_tells_free_occupied_or_nothing_of_a_place():
    free, occupied = RangeImage(_wall_at(20.0)).evidence(np.array([[10.0, 0, 0], [20.0, 0, 0], [30.0, 0, 0]]))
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
    low = _wall_at(20.0)
    low[:, 2] -= 1.5  # its beams are other elevation rows than the first wall's
    scans = [RangeImage(_wall_at(20.0)), RangeImage(low), RangeImage(np.zeros((0, 3))),
             RangeImage(_wall_at(12.0) @ np.diag([1.0, -1.0, 1.0]))]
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


def test_a_place_seen_occupied_more_often_than_free_is_kept():
    """A leaf inside a crown: some beams pass its place (a gap), more return from it. With
    ``occupied_weight`` 0 any free view makes it dynamic (the rule of old). Every scan counts as seeing
    it occupied here (``occupied_min_gap_frames`` 2), as they lie 2 to 6 frames off."""
    from types import SimpleNamespace

    def decide(weight, walls):
        mf = MotionFilter(MotionFilterParams(occupied_weight=weight, occupied_min_gap_frames=2))
        kf = SimpleNamespace(frame_index=0, T_odom_lidar=np.eye(4), cloud=np.array([[20.0, 0.0, 0.0]]),
                             dynamic=None)
        mf.add_keyframe(kf, np.array([1.0]))
        for i, x in enumerate(walls):
            mf.add_scan(2 * (i + 1), np.eye(4), _wall_at(x))
        return mf.finish()[0].dynamic[0]

    assert not decide(1.0, [30.0, 20.0, 20.0])  # free once, occupied twice
    assert decide(0.0, [30.0, 20.0, 20.0])
    assert decide(1.0, [30.0, 30.0, 20.0])  # free twice, occupied once: gone


def test_far_points_are_also_tested_against_the_scans_of_the_wider_window():
    """A point 40 m off (beyond ``far_m``) gets evidence from the far window's scans, before and after the
    keyframe; near points are not tested against those scans, nor far points against scans off the far
    stride; and the keyframe waits for the far window's end."""
    from types import SimpleNamespace

    def wall_y(y: float) -> np.ndarray:  # a wall across the +y axis
        return _wall_at(y)[:, [1, 0, 2]]

    scans = {-8: [_wall_at(20.0), wall_y(60.0)],  # the near point occupied, the far one free
             2: [_wall_at(30.0), wall_y(40.0)],  # the near point free, the far one occupied
             4: [_wall_at(15.0), wall_y(38.0)],  # both hidden
             6: [_wall_at(20.0), wall_y(40.0)],  # both occupied: beyond the near window, off the far stride
             8: [_wall_at(20.0), wall_y(60.0)]}  # the near point occupied, the far one free

    def decide(far_m):
        mf = MotionFilter(MotionFilterParams(window_frames=4, far_m=far_m, far_window_frames=8,
                                             far_stride_frames=4, cluster_m=None, occupied_min_gap_frames=2))
        kf = SimpleNamespace(frame_index=0, T_odom_lidar=np.eye(4),
                             cloud=np.array([[20.0, 0.0, 0.0], [0.0, 40.0, 0.0]]), dynamic=None)
        decided = {-8: mf.add_scan(-8, np.eye(4), np.vstack(scans[-8]))}  # kept until the far window ends
        mf.add_keyframe(kf, np.ones(2))
        decided |= {i: mf.add_scan(i, np.eye(4), np.vstack(w)) for i, w in scans.items() if i > 0}
        return [i for i, d in decided.items() if d], kf.dynamic

    at, dynamic = decide(far_m=30.0)  # near: free once; far: free twice (-8, 8), occupied once (2)
    assert at == [8] and dynamic.tolist() == [True, True]
    at, dynamic = decide(far_m=None)  # far: occupied once, never free
    assert at == [4] and dynamic.tolist() == [True, False]


def test_a_far_window_that_does_not_reach_beyond_the_near_one_is_a_config_error():
    from dslam.config import load_config
    from dslam.core.errors import ConfigError

    config = Path(__file__).resolve().parents[1] / "configs" / "kitti08_quick.yaml"
    for bad in ("far_window_frames=20", "far_stride_frames=3"):
        with pytest.raises(ConfigError, match=bad.split("=")[0]):
            load_config(config, [f"mapping.motion_filter.{bad}"])
    load_config(config, ["mapping.motion_filter.far_m=null", "mapping.motion_filter.far_window_frames=20"])


def test_shares_out_of_order_followers_above_the_guard_or_an_occupied_gap_past_the_window_are_errors():
    from dslam.config import load_config
    from dslam.core.errors import ConfigError

    config = Path(__file__).resolve().parents[1] / "configs" / "kitti08_quick.yaml"
    for bad in ("cluster_static_share=0.65", "follow_above_m=0.2", "follow_above_m=-0.1",
                "cluster_dynamic_share=1", "occupied_min_gap_frames=21", "occupied_min_gap_frames=0"):
        with pytest.raises(ConfigError, match=bad.split("=")[0]):
            load_config(config, [f"mapping.motion_filter.{bad}"])
    load_config(config, [f"mapping.motion_filter.{k}=null" for k in ("cluster_static_share",
                                                                 "follow_above_m")])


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


def test_threads_change_nothing_in_the_flags():
    from dslam.core.parallel import threads

    one = _drive(30)
    with threads(2):
        two = _drive(30)
    assert len(one) == len(two) and all(np.array_equal(a.dynamic, b.dynamic) for a, b in zip(one, two))
