"""The back end switched off (``backend.enabled: false``): a null object that takes every input and
changes nothing, so a robot never asks whether it has a back end."""

from __future__ import annotations

import numpy as np


class NullBackend:
    """No back end: keyframes keep their odometry poses, no peer frame is ever known."""

    def __init__(self) -> None:
        self.estimate: dict[int, np.ndarray] = {}
        self.peers: dict[str, int] = {}
        self.step_ms: list[float] = []
        self.step_keyframes: list[int] = []
        self.inputs: list = []

    def add_keyframe(self, k: int, T_odom_kf: np.ndarray, gnss=None) -> None:
        self.estimate[k] = T_odom_kf

    def add_peer_gnss(self, *a) -> None: ...
    def add_loop(self, *a, **kw) -> None: ...
    def add_own_loop(self, *a, **kw) -> None: ...
    def finish(self) -> None: ...
    def remove_loop(self, loop_id) -> bool: return False
    def frame_transform(self, peer: str) -> None: return None
    def trajectory(self) -> dict[int, np.ndarray]: return dict(self.estimate)
