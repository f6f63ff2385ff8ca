import numpy as np
import pytest

from dslam.comm.codec import MalformedMessage, decode, encode
from dslam.comm.messages import Header, Submap25D
from dslam.config.loader import validate
from dslam.core.errors import ConfigError
from dslam.core.geometry import inv, se2_to_T
from dslam.core.gnss import GnssFix, from_enu, plausible, to_enu
from dslam.datasets.gnss_receiver import GnssConfig, GnssReceiver
from dslam.datasets.split import RobotRange, split
from dslam.team import Team

DATUM = (49.0114, 8.4165, 115.0)


def test_enu_round_trip_and_sigmas():
    p = np.array([1234.5, -678.9, 12.3])
    obs = to_enu(from_enu(p, DATUM, 0.03, 0.06), DATUM)
    assert np.allclose(obs.p_enu, p, atol=1e-6)
    assert np.allclose(obs.sigmas, [0.03, 0.03, 0.06])


@pytest.mark.parametrize("fix,why", [
    (GnssFix(np.nan, 8.4, 100.0, 0.03, 0.06), "not finite"),
    (GnssFix(95.0, 8.4, 100.0, 0.03, 0.06), "off the globe"),
    (GnssFix(49.0, 8.4, 1e7, 0.03, 0.06), "off the globe"),
    (GnssFix(49.0, 8.4, 100.0, 0.0, 0.06), "sigmas"),
])
def test_implausible_fixes_are_named(fix, why):
    assert why in plausible(fix)
    assert plausible(GnssFix(49.0, 8.4, 100.0, 0.03, 0.06)) is None


def test_a_message_with_a_hostile_fix_is_refused():
    h = Header("r1", 3, 1.0, np.eye(4), np.eye(6) * 1e-4, GnssFix(49.0, 8.4, 100.0, -1.0, 0.06))
    msg = Submap25D(h, 1.0, np.zeros((4, 4), np.float32), np.ones((4, 4), bool))
    with pytest.raises(MalformedMessage, match="sigmas"):
        decode(encode(msg))


def test_receiver_noise_is_the_configured_one_and_repeatable():
    cfg = GnssConfig(simulate=True, sigma_h_m=0.5, sigma_v_m=1.0, every_frames=2, datum=DATUM)
    rx, T = GnssReceiver(cfg, stream=1), se2_to_T(300.0, 200.0, 0.3, 5.0)
    assert rx.fix(T, 1) is None
    errs = np.array([to_enu(rx.fix(T, 2 * i), DATUM).p_enu - T[:3, 3] for i in range(2000)])
    assert np.allclose(errs.std(0), [0.5, 0.5, 1.0], rtol=0.08) and np.allclose(errs.mean(0), 0, atol=0.06)
    assert rx.fix(T, 10) == GnssReceiver(cfg, stream=1).fix(T, 10)  # the same scan, the same fix
    assert rx.fix(T, 10) != GnssReceiver(cfg, stream=2).fix(T, 10)  # another robot, another receiver


def test_views_carry_fixes_of_the_true_position(tiny_sim_static):
    cfg = GnssConfig(simulate=True, datum=DATUM)
    v = split(tiny_sim_static, [RobotRange("r0", 10, 30)], cfg)[0]
    f = v.frame(4)
    assert np.linalg.norm(to_enu(f.gnss, DATUM).p_enu - v.gt_world[4][:3, 3]) < 0.3
    assert split(tiny_sim_static, [RobotRange("r0", 10, 30)])[0].frame(4).gnss is None


def test_simulating_fixes_needs_ground_truth(tiny_sim_static, monkeypatch):
    monkeypatch.setattr(type(tiny_sim_static), "gt_poses", property(lambda self: None))
    with pytest.raises(ConfigError, match="no ground truth"):
        split(tiny_sim_static, [RobotRange("r0", 0, 10)], GnssConfig(simulate=True))


def test_fixes_put_robots_in_one_frame_without_loops(tiny_sim_static):
    """Two robots that never see each other's places: the fixes alone place each in the other's frame."""
    ranges = [RobotRange("r0", 0, 60), RobotRange("r1", 60, 120)]
    cfg = validate({"robots": [{"name": r.name, "start": r.start, "stop": r.stop} for r in ranges],
                    "loops": {"enabled": False}, "mapping": {"enabled": False}, "gnss": {"simulate": True}})
    views = split(tiny_sim_static, ranges, cfg.gnss)
    team = Team(cfg, views)
    team.run()
    r0, r1 = team.robots
    T_true = inv(views[0].T_world_start) @ views[1].T_world_start  # r1's odometry frame in r0's
    err = inv(T_true) @ r0.backend.frame_transform("r1")
    assert abs(np.arctan2(err[1, 0], err[0, 0])) < 0.01
    # every keyframe of both robots, placed through r0's estimate of ENU, lies where the truth is (the frame
    # transform itself also carries r0's first odometry step, 0.4 m off on this tiny simulation)
    T_enu_r0 = inv(r0.backend.enu_transform())
    for view, robot, T_r0_robot in ((views[0], r0, np.eye(4)),
                                    (views[1], r1, r0.backend.frame_transform("r1"))):
        est = robot.backend.trajectory()
        errs = [np.linalg.norm((T_enu_r0 @ T_r0_robot @ est[kf.id])[:3, 3]
                               - view.gt_world[kf.frame_index][:3, 3])
                for kf in robot.keyframes]
        # measured medians of r1: 0.03 m with peer fixes moving e (the default), 0.15 m with e held in r0's
        # peer-fix factors (the option)
        assert np.median(errs) < 0.25, (robot.name, errs)
    assert r1.T_reference_own() is not None
    # without the mode nothing joins
    team2 = Team(validate({**cfg.model_dump(mode="json"), "gnss": {"simulate": False}}),
                 split(tiny_sim_static, ranges))
    team2.run()
    assert team2.robots[0].backend.frame_transform("r1") is None



def test_a_settling_peer_s_fixes_enter_once_each_on_the_pose_it_settled(tiny_sim_static):
    """``comm.pose: settled``: every submap carries the keyframe ``settle_after`` before it as the sender's
    back end estimates it then, with its fix; the receiver ties each such fix once, to that pose, and the
    submap's own fix not at all."""
    ranges = [RobotRange("r0", 0, 60), RobotRange("r1", 60, 120)]
    robots = [{"name": r.name, "start": r.start, "stop": r.stop} for r in ranges]
    seen = {}
    for pose in ("settled", "estimate"):
        cfg = validate({"robots": robots, "loops": {"enabled": False}, "mapping": {"enabled": False},
                        "gnss": {"simulate": True}, "comm": {"pose": pose, "settle_after": 3}})
        team = Team(cfg, split(tiny_sim_static, ranges, cfg.gnss))
        team.run()
        r0, r1 = team.robots
        seen[pose] = [e for e in r0.backend.inputs if type(e).__name__ == "PeerGnssAdded"]
        # the frame its poses are reported in travels with its result, for placing its odometry alike
        G = r1.result().extra.get("T_shared_odom")
        assert (G is not None) == (pose == "settled")
        if G is not None:
            assert np.allclose(G, r1.shared.T_shared_odom())
    n = len(r1.keyframes)
    assert n > 6
    settled, at_once = seen["settled"], seen["estimate"]
    assert len(at_once) == n and len(settled) == n - 3  # the last three never settle
    # the same fixes, in the sender's order; the poses are the sender's later estimates of them
    assert all(np.array_equal(a.gnss.p_enu, b.gnss.p_enu) for a, b in zip(settled, at_once))
    moved = [np.linalg.norm(a.T_odom_peer_j[:3, 3] - b.T_odom_peer_j[:3, 3])
             for a, b in zip(settled, at_once)]
    assert max(moved) > 1e-4, moved
