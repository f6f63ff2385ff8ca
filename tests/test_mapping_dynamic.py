from pathlib import Path

import numpy as np
import pytest

from dslam.core.geometry import make_T
from dslam.frontend.keyframes import KeyframeSelector
from dslam.frontend.submaps import height_grid
from dslam.grids.ground import height_over, local_ground
from dslam.grids.heightgrid import GridParams
from dslam.mapping.dynamic import MotionFilter, MotionFilterParams
from tests.helpers import box_mesh, scan_meshes, street_scene, wall_at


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
            mf.add_scan(2 * (i + 1), np.eye(4), wall_at(30.0))
        return mf.finish()[0].dynamic

    dyn = decide(MotionFilterParams())
    assert dyn[:len(car)].all() and dyn[len(car):].tolist() == [True, False, False]
    assert not decide(MotionFilterParams(follow_above_m=None))[len(car):].any()


def test_a_keyframe_is_judged_by_its_clusters_votes_and_its_followers_by_the_judged_points():
    """judge: a car whose points are mostly unflagged (no votes of their own) but whose votes are mostly
    free goes whole, and its low point with it (followers take the cluster's verdict, not the points' own
    flags); a crown whose few flagged leaves are outvoted by its occupied votes stays whole. The
    keyframe's geometry, found once, judges it as afresh under other votes."""
    from dslam.mapping.dynamic import Evidence, Geometry, judge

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
    g = Geometry.of(cloud, ev, MotionFilterParams(cluster_dynamic_share=0.9))  # the votes play no part
    for q in (MotionFilterParams(), MotionFilterParams(cluster_dynamic_share=0.2, cluster_static_share=None),
              MotionFilterParams(occupied_min_gap_frames=12, min_votes=3)):
        assert np.array_equal(judge(cloud, ev, q, g), judge(cloud, ev, q))
    crown_too = MotionFilterParams(cluster_dynamic_share=0.1, cluster_static_share=None)
    assert judge(cloud, ev, crown_too, g)[40:80].all()
    with pytest.raises(ValueError, match="another cluster size"):
        judge(cloud, ev, MotionFilterParams(cluster_m=1.0), g)


def test_the_filter_keeps_a_car_that_joined_a_parked_ones_cluster():
    """judge passes cluster_keep_points on: the car of a car-past-a-parked-one scene stays flagged under
    the defaults (groups of 40), and nothing is flagged without kept groups."""
    from dslam.mapping.dynamic import Evidence, judge
    from tests.helpers import car_past_a_parked_one

    pts, _, free, occupied = car_past_a_parked_one()
    n = len(pts)
    ev = Evidence(np.arange(n), free, occupied[:, None].astype(np.uint8), np.array([10]),
                  np.zeros(0, np.int64))
    dyn = judge(pts, ev, MotionFilterParams())
    assert dyn[400:460].all() and not dyn[:400].any() and not dyn[460:].any()
    assert not judge(pts, ev, MotionFilterParams(cluster_keep_points=None)).any()


def test_only_the_farther_scans_count_as_seeing_a_place_occupied():
    """A car pacing the robot is seen occupied by the scans 2 and 4 frames away (it has hardly moved) and
    free by the farther ones. With occupied_min_gap_frames 6 its side (free 2, occupied 2 near) is flagged
    on its own evidence and its roof (no free vote, occupied 4 near) goes with its cluster; with 2 (every
    scan counts) neither, and the cluster, mostly occupied votes, is static whole. A crown seen occupied
    by the farther scans stays under both."""
    from dslam.mapping.dynamic import Evidence, judge

    rng = np.random.default_rng(1)
    cloud = np.vstack([rng.uniform(-0.5, 0.5, (30, 3)) + (10.0, 3.0, 1.0),
                       rng.uniform(-0.5, 0.5, (30, 3)) + (20.0, 0.0, 4.0)])
    gaps = np.array([2, 4, 6, 8, 10, 20])
    occupied = np.zeros((60, len(gaps)), np.uint8)
    occupied[:10, 0] = 2  # the car's side: the scans 2 frames before and after
    occupied[10:30, :2] = 2  # its roof: before and after, 2 and 4 frames away
    occupied[30:, 2:] = 2  # the crown: every farther scan
    free = np.r_[np.full(10, 2), np.zeros(20), np.ones(30)].astype(np.int32)
    ev = Evidence(np.arange(60), free, occupied, gaps, np.zeros(0, np.int64))
    assert ev.occupied(6).tolist() == [0] * 30 + [8] * 30
    assert ev.occupied(4).tolist() == [0] * 10 + [2] * 20 + [8] * 30 and ev.occupied(2)[10] == 4
    near_too = MotionFilterParams(occupied_min_gap_frames=2)
    dyn = judge(cloud, ev, MotionFilterParams(occupied_min_gap_frames=6))
    assert dyn[:30].all() and not dyn[30:].any()
    assert not judge(cloud, ev, near_too).any()
    own = judge(cloud, ev, MotionFilterParams(occupied_min_gap_frames=6, cluster_m=None))  # own flags only
    assert own[:10].all() and not own[10:].any()
    assert not judge(cloud, ev, near_too.model_copy(update=dict(cluster_m=None))).any()


def test_the_filter_records_each_scans_occupied_vote_by_its_gap():
    """A far wall point (30 m, past far_m) of keyframe 0 is seen at its place by the scans 2 frames before
    and after (two votes in gap 2's column), 4 after (one) and, from the far window, 8 after (one); the scan
    6 after is off the far stride, and the near point (20 m) is tested by the near window's scans only,
    which all see it free."""
    from types import SimpleNamespace

    seen = []
    p = MotionFilterParams(window_frames=4, far_m=25.0, far_window_frames=8, far_stride_frames=4,
                           occupied_min_gap_frames=2)
    mf = MotionFilter(p, on_evidence=lambda kf, ev: seen.append(ev))
    kf = SimpleNamespace(frame_index=0, T_odom_lidar=np.eye(4), cloud=np.array([[30.0, 0, 0], [20.0, 0, 0]]),
                         dynamic=None)
    mf.add_scan(-2, np.eye(4), wall_at(30.0))
    mf.add_keyframe(kf, None)
    for i in (2, 4, 6, 8):
        mf.add_scan(i, np.eye(4), wall_at(30.0))
    mf.finish()
    ev = seen[0]
    assert ev.gaps.tolist() == [2, 4, 8] and ev.occupied_by_gap.tolist() == [[2, 1, 1], [0, 0, 0]]
    assert ev.free.tolist() == [0, 3] and ev.occupied(4).tolist() == [2, 0]
    assert ev.occupied(8).tolist() == [1, 0]


def test_a_keyframe_on_an_odd_frame_is_tested_at_the_same_gaps_as_one_on_an_even_frame():
    """Scans come every frame; keyframes at frames 0 and 1 are both tested against the scans 2 and 4
    frames away and, for the far point, 8 away (the far stride counted from the keyframe): the same gaps,
    the same votes. Scans kept only on even frames gave the keyframe at 1 gaps 3, 5 and 7."""
    from types import SimpleNamespace

    def evidence(k, **params):
        seen = []
        p = MotionFilterParams(**(dict(window_frames=4, far_m=25.0, far_window_frames=8, far_stride_frames=4,
                                       occupied_min_gap_frames=2) | params))
        mf = MotionFilter(p, on_evidence=lambda kf, ev: seen.append(ev))
        kf = SimpleNamespace(frame_index=k, T_odom_lidar=np.eye(4), cloud=np.array([[30.0, 0, 0]]),
                             dynamic=None)
        for i in range(k - p.reach_frames, k + p.reach_frames + 1):
            if i == k:
                mf.add_keyframe(kf, None)
            mf.add_scan(i, np.eye(4), wall_at(30.0))
        mf.finish()
        return seen[0]

    even, odd = evidence(0), evidence(1)
    assert even.gaps.tolist() == odd.gaps.tolist() == [2, 4, 8]
    assert even.occupied_by_gap.tolist() == odd.occupied_by_gap.tolist() == [[2, 2, 2]]
    # steps of 3 from each of three keyframes; an odd nearest gap still counts from the keyframe
    threes = dict(window_frames=6, stride_frames=3, min_gap_frames=3, occupied_min_gap_frames=3,
                  far_window_frames=12, far_stride_frames=6)
    assert [evidence(k, **threes).gaps.tolist() for k in (0, 1, 2)] == [[3, 6, 12]] * 3
    assert [evidence(k, min_gap_frames=1).gaps.tolist() for k in (0, 1)] == [[2, 4, 8]] * 2


def test_a_newly_visible_wall_is_not_called_dynamic():
    """Wall points behind the parked car appear only once the sensor has passed it: still static."""
    kfs = _drive()
    late = [k for k in kfs if k.frame_index >= 16]
    wall = np.concatenate([(k.cloud[:, 1] + k.T_odom_lidar[1, 3] > 11.5)
                           & (np.abs(k.cloud[:, 0] + k.T_odom_lidar[0, 3] - 14) < 2.5)
                           for k in late])
    dyn = np.concatenate([k.dynamic for k in late])
    assert wall.sum() > 20 and not dyn[wall].any()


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
            mf.add_scan(2 * (i + 1), np.eye(4), wall_at(x))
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
        return wall_at(y)[:, [1, 0, 2]]

    scans = {-8: [wall_at(20.0), wall_y(60.0)],  # the near point occupied, the far one free
             2: [wall_at(30.0), wall_y(40.0)],  # the near point free, the far one occupied
             4: [wall_at(15.0), wall_y(38.0)],  # both hidden
             6: [wall_at(20.0), wall_y(40.0)],  # both occupied: beyond the near window, off the far stride
             8: [wall_at(20.0), wall_y(60.0)]}  # the near point occupied, the far one free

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
    load_config(config, ["mapping.motion_filter.occupied_min_gap_frames=20"])  # the window's last scan
    with pytest.raises(ConfigError, match="occupied_min_gap_frames"):  # 3 frames in steps of 2: the last is 2
        load_config(config, ["mapping.motion_filter.window_frames=3", "mapping.motion_filter.far_m=null",
                             "mapping.motion_filter.occupied_min_gap_frames=3"])


def test_threads_change_nothing_in_the_flags():
    from dslam.core.parallel import threads

    one = _drive(30)
    with threads(2):
        two = _drive(30)
    assert len(one) == len(two) and all(np.array_equal(a.dynamic, b.dynamic) for a, b in zip(one, two))
