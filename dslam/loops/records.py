"""What the loop detector keeps and hands on: its candidates, its online queries (for recall@1) and the
loops it verified for a peer (``loops.verify: newer``). Plain data."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dslam.loops.se2 import from_xyyaw


@dataclass
class Candidate:
    own_kf: int
    peer: str
    peer_kf: int
    score: float
    coarse: np.ndarray  # (x, y, yaw) of T_own_peer from the descriptor
    refined: np.ndarray | None = None  # after ICP
    fitness: float = 0.0
    in_pcm: bool = False  # passed ICP and was handed to PCM

    @property
    def T_own_peer(self) -> np.ndarray:
        return from_xyyaw(self.refined if self.refined is not None else self.coarse)


@dataclass
class Query:
    """One online query (for recall@1): keyframe ``kf`` of robot ``robot`` against the keyframes of robot
    ``db`` that could answer it then, whose ids lie in ``db_lo`` to ``db_hi - 1`` (robot ``db``'s ids);
    ``top`` is the best verified match (None without one) and ``score`` its descriptor score. ``robot`` and
    ``db`` are both the robot itself for a query along its own path."""

    robot: str
    kf: int
    db: str
    top: int | None
    score: float
    db_lo: int
    db_hi: int


@dataclass
class SharedLoop:
    """A loop between our keyframe ``own_kf`` and ``peer``'s keyframe ``peer_kf``, verified by one of the
    two robots: ``xyyaw`` is T_own_peer (m, m, rad), ``fitness`` the verifier's ICP inlier share. In the
    detector's outbox, one we verified, which the robot sends as a
    :class:`dslam.comm.messages.LoopClosure`; in ``received``, one the peer verified and we took."""

    peer: str
    own_kf: int
    peer_kf: int
    xyyaw: np.ndarray
    fitness: float
