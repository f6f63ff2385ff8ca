"""The frame a robot shares its poses in, when GNSS places its graph and it settles what it sends
(``comm.pose: settled``).

A back end's estimates ``x_k`` are in the robot's odometry frame ``odom``, held there by the prior on the
first keyframe; GNSS fixes enter through ``e`` = ``T_odom_enu``. Roll and pitch of ``e`` are weakly
observed (the fixes lie near a plane), and every keyframe far from the first moves with them: on the
KITTI-08 RTK run, r0's sliding window held ``e``'s pitch 5-14 mrad off where the final global pass put
it, all the way through the run. A peer that fits one rigid frame transform to the poses we sent then
fits them in the window's frame, not in the frame of our final trajectory (measured: r1's transform of
r0's frame 4-6 mrad and 0.4 m off, which kept r0's joint ATE at 0.45 m against 0.05 m in its own frame).

So the robot shares its poses in a frame ``shared`` that stays where ``e`` first stood: with ``E0`` the
first estimate of ``e`` after the step that placed it,

    T_shared_odom = E0 @ inv(e),

and every pose the robot hands out (the pose sent with a submap and the settled one, its trajectory, its
frame transforms of peers and so its place in the team's shared frame) is ``T_shared_odom`` applied to
the back end's. The fixes pin positions in ENU, so what the robot sends at any moment, and its final
trajectory, are in one frame. Before ``e`` is placed, without GNSS, or when the robot does not settle
(``comm.pose: odometry`` or ``estimate``), ``T_shared_odom`` is the identity. Frames are
``T_<to>_<from>``, 4x4, metres.
"""

from __future__ import annotations

import numpy as np

from dslam.core.geometry import inv


class SharedPoses:
    """The back end's outputs in the frame the robot shares (module docstring); ``anchored`` False: the
    back end's own."""

    def __init__(self, backend, anchored: bool):
        self.backend, self.anchored = backend, anchored
        self.E0: np.ndarray | None = None  # T_odom_enu right after the step that placed it

    def observe(self) -> None:
        """Called after each own keyframe's step: keeps ``E0`` once GNSS has placed ``e``."""
        if self.anchored and self.E0 is None:
            self.E0 = self.backend.enu_transform()

    def T_shared_odom(self) -> np.ndarray:
        """The back end's odometry frame in the shared frame now (identity until ``E0`` is kept)."""
        e = self.backend.enu_transform() if self.E0 is not None else None
        return np.eye(4) if e is None else self.E0 @ inv(e)

    def pose(self, k: int) -> np.ndarray:
        """``T_shared_kf`` of own keyframe ``k``."""
        return self.T_shared_odom() @ self.backend.estimate[k]

    def trajectory(self) -> dict[int, np.ndarray]:
        """``T_shared_kf`` of every own keyframe."""
        G = self.T_shared_odom()
        return {k: G @ T for k, T in self.backend.trajectory().items()}

    def frame_transform(self, peer: str) -> np.ndarray | None:
        """``T_shared_peer``: the frame peer ``peer`` shares its poses in, in ours; None before any link."""
        T = self.backend.frame_transform(peer)
        return None if T is None else self.T_shared_odom() @ T
