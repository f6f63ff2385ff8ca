import numpy as np

from dslam.comm.messages import SharedFrame
from dslam.core.geometry import inv, se2_to_T
from dslam.robot.shared_frame import FrameChain

# the robots' odometry frames in a world (unknown to them)
W = {"r0": se2_to_T(0.0, 0.0, 0.0), "r1": se2_to_T(50.0, 20.0, 1.0), "r2": se2_to_T(-30.0, 80.0, -2.0),
     "r3": se2_to_T(10.0, -40.0, 0.4)}


def _links(*pairs):
    """A back end's frame transforms T_own_peer for the peers it met."""
    def frame_transform(own):
        return lambda peer: inv(W[own]) @ W[peer] if (own, peer) in pairs else None
    return frame_transform


def test_a_chain_r2_r1_r0_places_r2_in_r0s_frame():
    ft = _links(("r1", "r0"), ("r2", "r1"))
    r1, r2 = FrameChain("r1", "r0"), FrameChain("r2", "r0")
    assert r2.resolve(ft("r2")) is None  # r1 has not said where it stands yet
    f1 = r1.resolve(ft("r1"))
    assert f1.hops == 1 and np.allclose(f1.T_reference_odom, inv(W["r0"]) @ W["r1"])
    r2.on_peer_frame("r1", f1)  # what r1's next header carries
    f2 = r2.resolve(ft("r2"))
    assert f2.hops == 2 and f2.reference == "r0"
    assert np.allclose(f2.T_reference_odom, inv(W["r0"]) @ W["r2"])
    r3 = FrameChain("r3", "r0")  # and on down the chain: r3 met only r2
    r3.on_peer_frame("r2", f2)
    assert r3.resolve(_links(("r3", "r2"))("r3")).hops == 3
    assert FrameChain("r0", "r0").resolve(ft("r0")).hops == 0


def test_the_composed_frame_follows_both_links_as_they_improve():
    r2 = FrameChain("r2", "r0")
    r2.on_peer_frame("r1", SharedFrame("r0", inv(W["r0"]) @ W["r1"] @ se2_to_T(2.0, 0.0, 0.0), 1))
    T_r2_r1 = inv(W["r2"]) @ W["r1"]
    before = r2.resolve(lambda p: T_r2_r1 if p == "r1" else None).T_reference_odom
    r2.on_peer_frame("r1", SharedFrame("r0", inv(W["r0"]) @ W["r1"], 1))  # r1's link improved
    after = r2.resolve(lambda p: T_r2_r1 if p == "r1" else None).T_reference_odom
    assert np.allclose(after, inv(W["r0"]) @ W["r2"]) and not np.allclose(before, after)
    better = r2.resolve(lambda p: T_r2_r1 @ se2_to_T(0.5, 0.0, 0.0) if p == "r1" else None)  # ours moved
    assert not np.allclose(better.T_reference_odom, after)


def test_a_direct_link_and_fewer_hops_win_and_other_references_are_ignored():
    r3 = FrameChain("r3", "r0")
    r3.on_peer_frame("r1", SharedFrame("r0", inv(W["r0"]) @ W["r1"], 1))
    r3.on_peer_frame("r2", SharedFrame("r0", np.eye(4), 2))  # a worse chain, and a wrong place
    r3.on_peer_frame("r4", SharedFrame("x9", np.eye(4), 0))  # another team's reference
    assert "r4" not in r3.peers
    ft = _links(("r3", "r1"), ("r3", "r2"))("r3")
    f = r3.resolve(ft)
    assert f.hops == 2 and np.allclose(f.T_reference_odom, inv(W["r0"]) @ W["r3"])
    direct = r3.resolve(_links(("r3", "r0"), ("r3", "r2"))("r3"))
    assert direct.hops == 1 and np.allclose(direct.T_reference_odom, inv(W["r0"]) @ W["r3"])


def test_a_frame_that_cannot_be_is_ignored_and_the_codec_refuses_absurd_hops():
    import pytest

    from dslam.comm.codec import MalformedMessage, decode, encode
    from dslam.comm.messages import Header, Submap25D

    r2 = FrameChain("r2", "r0")
    r2.on_peer_frame("r1", SharedFrame("r0", np.eye(4), 0))  # r1 is not the reference
    r2.on_peer_frame("r3", SharedFrame("r0", np.eye(4), 200))
    r2.on_peer_frame("r2", SharedFrame("r0", np.eye(4), 1))  # our own name
    assert r2.peers == {}
    r2.on_peer_frame("r0", SharedFrame("r0", np.eye(4), 0))
    assert list(r2.peers) == ["r0"]
    h = Header("r1", 3, 1.0, np.eye(4), frame=SharedFrame("r0", np.eye(4), 255))
    with pytest.raises(MalformedMessage, match="255 links"):
        decode(encode(Submap25D(h, 1.0, np.zeros((4, 4), np.float32), np.ones((4, 4), bool))))
    plain = encode(Submap25D(Header("r1", 3, 1.0, np.eye(4)), 1.0, np.zeros((4, 4), np.float32),
                             np.ones((4, 4), bool)))
    assert plain[4] == 1  # without a frame, written as version 1: robots of either version read it
