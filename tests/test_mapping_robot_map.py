import numpy as np

from dslam.comm.bus import Status
from dslam.config.loader import validate
from dslam.datasets.split import RobotRange, split
from dslam.grids.heightgrid import HeightGrid
from dslam.mapping.robot_map import MapConfig, NullMap, RobotMap, grid_columns
from dslam.team import Team


def _team(tiny_sim, **tree):
    ranges = [RobotRange("r0", 0, 60), RobotRange("r1", 60, 120)]
    cfg = validate({"robots": [{"name": r.name, "start": r.start, "stop": r.stop} for r in ranges], **tree})
    team = Team(cfg, split(tiny_sim, ranges))
    team.run()
    return team


def test_a_late_submap_is_merged_and_its_poses_join_the_graph(tiny_sim_static):
    """r0 -> r1 is down from 2 s to the end of the run (6 s); the link holds what r0 sends and delivers it
    when it is back. The loops between r1 and r0 involve r0's last keyframes, all of them late."""
    link = {"outages": [[2.0, 6.5]], "outage_mode": "queue"}
    team = _team(tiny_sim_static, comm={"bus": {"links": {"r0->r1": link}}})
    r0, r1 = team.robots
    late = [r for r in team.bus.stats.records if r.sender == "r0" and r.t_sent >= 2.0]
    assert late and all(r.status is Status.DELIVERED and r.t_delivered == 6.5 for r in late)
    late_kfs = {kf.id for kf in r0.keyframes if kf.t >= 2.0}
    anchors = {k for (robot, k) in r1.map.points.anchors if robot == "r0"}
    assert anchors == {kf.id for kf in r0.keyframes}  # every submap merged, the late ones too
    placed = {k for (robot, k), a in r1.map.points.placed() if robot == "r0"}
    assert late_kfs <= placed  # and placed in r1's shared frame
    assert any(j in late_kfs for (peer, i, j) in r1.sync.fed)  # a loop to a late submap is in the graph


def test_own_points_are_flagged_not_lost_and_the_map_is_in_the_shared_frame(tiny_sim_static):
    team = _team(tiny_sim_static)
    r1 = team.robots[1]
    own = [a for (robot, _), a in r1.map.points.anchors.items() if robot == "r1"]
    assert len(own) == len(r1.keyframes) and all(a.removed.shape == (len(a.points),) for a in own)
    assert r1.T_reference_own() is not None and r1.map.raster is not None
    cloud = r1.map.points.cloud()
    assert len(cloud) > 1000 and len(cloud) < r1.map.points.raw_points()


def test_mapping_can_be_switched_off(tiny_sim_static):
    team = _team(tiny_sim_static, mapping={"enabled": False})
    assert isinstance(team.robots[0].map, NullMap)
    assert isinstance(RobotMap("r0", team.robots[0].cfg.mapping.model_copy(update={"enabled": True})),
                      RobotMap)


def test_grid_columns_stand_on_the_assumed_ground():
    h = np.full((4, 4), np.nan, np.float32)
    h[1, 2] = 2.0
    pts = grid_columns(HeightGrid(h, np.zeros((4, 4), bool), 1.0), 0.5, 1.73)
    assert np.allclose(pts[:, :2], [0.5, -0.5]) and np.isclose(pts[:, 2].max(), 2.0 - 1.73)
    assert np.isclose(pts[:, 2].min(), 0.5 - 1.73)


def test_the_configured_ground_decides_which_points_the_motion_filter_may_call_dynamic():
    """A 6 % slope: over the flat-cells ground its points are all held by the guard; over the lowest
    return in the window, part of the slope is tested too."""
    from types import SimpleNamespace

    from dslam.grids.heightgrid import GridParams, build_height_grid

    g = np.arange(-20, 20, 0.25) + 0.125
    X, Y = np.meshgrid(g, g)
    slope = np.c_[X.ravel(), Y.ravel(), 0.06 * X.ravel() - 1.73]
    grid = build_height_grid(slope, np.zeros(3), GridParams(max_rays=0))
    tested = {}
    for method in ("flat_cells", "lowest_return"):
        cfg = MapConfig.model_validate({"ground": {"method": method}})
        m = RobotMap("r0", cfg)
        kf = SimpleNamespace(id=0, cloud=slope, frame_index=0, dynamic=None, labels=None)
        m.on_keyframe(kf, grid, slope)
        tested[method] = m.motion._pending[0].above_ground.mean()
    assert tested["flat_cells"] == 0.0
    assert tested["lowest_return"] > 0.2
