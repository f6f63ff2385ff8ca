"""Dynamic point removal, frame to frame (eq. 4 of Han et al. 2024).

The paper transforms the previous scan into the current one, P'_{t-1} = T^t_{t-1} P_{t-1}, and calls the
points whose disparity says they moved dynamic. dslam tests each keyframe's points against the scans
around it in time: keyframe point p is *seen through* by scan s when s's beams passed p's place (in s's
frame, T_s_kf p) and returned from farther (:class:`~dslam.mapping.rangeimage.RangeImage`). A car that
drove by leaves points in space that the scans before and after it saw empty.

Three guards keep static surfaces: (1) a surface newly visible, hidden from scan s by something nearer or
outside its view, gives s no evidence at all, since unknown and nearer returns veto; (2) points near the
ground (within ``min_height_m`` above the keyframe's local ground, :mod:`dslam.grids.ground`) are not
tested, since at grazing angles neighbouring beams of the ground legitimately return from much farther;
(3) a scan whose return lies at the point (within the margin) saw its place occupied, and a point stays
unless the scans that saw its place free outnumber ``occupied_weight`` times those (a leaf inside a tree
crown: some beams pass its place through a gap, more return from around it).

Only the scans at least ``occupied_min_gap_frames`` (4) from the keyframe count as seeing a place
occupied: a car driving beside or ahead of the robot at nearly its speed has hardly moved in the nearer
scans (at 20 m the margin is 1.1 m, which a car 2.8 m/s faster than the robot covers in 4 frames), so
their returns at its points say nothing of whether it moves, and they outvoted the free votes of the
scans farther off. A static surface is seen occupied from the farther scans too. Free votes count from
every scan.

Objects as a whole (:func:`judge`): a point's own evidence misses parts of a car (a roof with sky behind
it, a side seen at grazing incidence) and wrongly takes some leaves of a crown, so the tested points are
split into clusters of touching ``cluster_m`` voxels (:mod:`dslam.mapping.clusters`, objects standing
clear of the untested ground) and each cluster is judged by all the votes its points got: a cluster
whose free votes are more than ``cluster_dynamic_share`` of them is dynamic whole, one with less than
``cluster_static_share`` static whole, the others keep their points' own flags. A car driving past a
parked one, a hedge or a wall joins that object's cluster, whose votes are mostly occupied: with
``cluster_keep_points`` the static vote leaves alone the flagged points that touch one another in
groups of at least that many, which a car's are and a crown's few flagged leaves are not. The untested
points just under the guard (over ``follow_above_m``) go with most of the tested points within
``follow_radius_m``: the low edge of a car, not the road under it. The shares, the groups kept and the
occupied gap were read off a curve of every setting on simulated KITTI-08, with ground-truth poses and with
a run's odometry, at each keyframe phase (``experiments/cluster_shares.py``); the figures are in
docs/map.md.

Scans within ``window_frames`` before and after the keyframe are used, one every ``stride_frames``
counted from the keyframe's own frame, so that every keyframe sees the same gaps (2, 4, ..., 20). Every
scan's range image is kept for that (about 0.23 MB a scan, 81 of them), since a keyframe on an odd frame
needs the odd scans; with only the even scans kept, it saw gaps 3, 5, ..., 19, and its occupied gap of 6
was 7 frames (docs/map.md gives what that cost). A consecutive scan (the paper's choice) moves a car by
about 1 m at 10 Hz, comparable to the margins, so a window of about a second gives clearer evidence.
Points beyond ``far_m`` (40 m) are also tested against the scans up to ``far_window_frames`` (40) away,
one every ``far_stride_frames`` (4), counted from the keyframe too: a far car's background lies beyond
the detection level, so its place is seen free only from nearer, seconds later.
On the two windows (same scans, ground-truth poses) this took dynamic removal from 88.9 to 93.3 % and
88.3 to 89.2 %, static removal from 0.83 to 0.85 % and 0.84 to 0.88 % (from 35 m: 93.5 / 0.88 % and
89.3 / 0.90 %; the whole window at 40 frames, every fourth scan: 92.7 / 0.97 % on the first). A
keyframe is decided once the scans after it have arrived (:attr:`MotionFilterParams.reach_frames`
later), or at :meth:`MotionFilter.finish`.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from dslam.core.geometry import inv, transform_points
from dslam.core.parallel import current_threads, thread_map
from dslam.mapping.clusters import Neighbourhood, vote_by_cluster, voxel_clusters
from dslam.mapping.rangeimage import RangeImage, RangeImageParams, evidence_many


class MotionFilterParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    enabled: bool = True
    window_frames: int = Field(20, ge=1)
    stride_frames: int = Field(2, ge=1, description="a keyframe is tested against one scan every this "
                               "many frames, counted from its own")
    min_gap_frames: int = Field(2, ge=1, description="scans this close to the keyframe's own are skipped")
    min_votes: int = Field(1, ge=1, description="scans that must see a point's place free")
    occupied_weight: float = Field(1.0, ge=0, description="a point is dynamic only if more scans saw its "
                                   "place free than this times the scans that saw it occupied (0: any free)")
    occupied_min_gap_frames: int = Field(4, ge=1, description="only scans at least this many frames from "
                                         "the keyframe count as seeing a place occupied: a car driving at "
                                         "about the robot's speed is still where it was in the nearer ones "
                                         "(gaps are multiples of stride_frames: an odd value acts as the "
                                         "next even one)")
    cluster_m: float | None = Field(0.5, gt=0, description="voxels of the clusters (objects) a keyframe's "
                                    "tested points are split into (None: no clusters)")
    cluster_dynamic_share: float = Field(0.45, ge=0, lt=1, description="a cluster whose free votes are more "
                                         "than this share of all its votes is dynamic as a whole")
    cluster_static_share: float | None = Field(0.3, ge=0, lt=1, description="a cluster whose free votes are "
                                               "less than this share of its votes is static as a whole "
                                               "(None: its points keep their own flags)")
    cluster_keep_points: int | None = Field(40, ge=1, description="in a static-whole cluster, points "
                                            "flagged on their own votes that touch one another (clustered "
                                            "alone at cluster_m voxels) in groups of at least this many keep "
                                            "their flags: a car driving past a parked one (None: none kept)")
    min_height_m: float = Field(0.2, ge=0, description="points at most this over the local ground are not "
                                "tested (the ground guard)")
    follow_above_m: float | None = Field(0.1, ge=0, description="untested points higher than this over the "
                                         "local ground go with the tested points around them (None: stay)")
    follow_radius_m: float = Field(0.75, gt=0, description="how near those tested points lie")
    far_m: float | None = Field(40.0, gt=0, description="points farther than this from the keyframe's sensor "
                                "are also tested against the scans up to far_window_frames (None: not)")
    far_window_frames: int = Field(40, ge=1)
    far_stride_frames: int = Field(4, ge=1)
    range_image: RangeImageParams = RangeImageParams()

    @model_validator(mode="after")
    def _consistent(self) -> MotionFilterParams:
        if self.cluster_static_share is not None and self.cluster_static_share > self.cluster_dynamic_share:
            raise ValueError(f"cluster_static_share ({self.cluster_static_share}) must not exceed "
                             f"cluster_dynamic_share ({self.cluster_dynamic_share})")
        if self.follow_above_m is not None and self.follow_above_m >= self.min_height_m:
            raise ValueError(f"follow_above_m ({self.follow_above_m}) must lie below min_height_m "
                             f"({self.min_height_m}): it names untested points; null for none")
        last = self.window_frames - self.window_frames % self.stride_frames  # the farthest near gap
        if self.occupied_min_gap_frames > last:
            raise ValueError(f"occupied_min_gap_frames ({self.occupied_min_gap_frames}) must not exceed the "
                             f"farthest gap of the near window ({last}: window_frames {self.window_frames} "
                             f"in steps of stride_frames {self.stride_frames}): none of its scans would "
                             "count as occupied")
        if self.far_m is not None and self.far_window_frames <= self.window_frames:
            raise ValueError(f"far_window_frames ({self.far_window_frames}) must exceed window_frames "
                             f"({self.window_frames}) when far_m is set")
        if self.far_m is not None and self.far_stride_frames % self.stride_frames:
            raise ValueError(f"far_stride_frames ({self.far_stride_frames}) must be a multiple of "
                             f"stride_frames ({self.stride_frames}): the far window's scans are among the "
                             "near window's steps")
        return self

    @property
    def reach_frames(self) -> int:
        """How many frames after a keyframe the last scan it is tested against comes."""
        return max(self.window_frames, self.far_window_frames if self.far_m is not None else 0)


@dataclass
class _Scan:
    index: int
    T_odom_lidar: np.ndarray
    image: RangeImage


@dataclass
class Evidence:
    """What the scans around a keyframe told of its points: ``tested`` (T,) indices into its cloud, the
    points above the ground guard; ``free`` (T,) the scans that saw each one's place free;
    ``occupied_by_gap`` (T, G) the scans that saw it occupied, by their distance in frames from the
    keyframe, ``gaps`` (G,) increasing; ``followers`` (F,) indices of the untested points that go with
    those around them."""

    tested: np.ndarray
    free: np.ndarray
    occupied_by_gap: np.ndarray
    gaps: np.ndarray
    followers: np.ndarray

    def occupied(self, min_gap: int) -> np.ndarray:
        """(T,) the scans at least ``min_gap`` frames from the keyframe that saw each place occupied."""
        return self.occupied_by_gap[:, self.gaps >= min_gap].sum(axis=1, dtype=np.int32)


@dataclass
class _Pending:
    kf: object  # a Keyframe
    above_ground: np.ndarray  # (N,) bool: tested, may be called dynamic on their own evidence
    follower: np.ndarray  # (N,) bool: untested, go with the tested points around them


class MotionFilter:
    """Feed every scan (:meth:`add_scan`) and every keyframe (:meth:`add_keyframe`); decided keyframes
    get ``kf.dynamic`` (N,) bool and are returned by the call that decides them."""

    def __init__(self, params: MotionFilterParams = MotionFilterParams(),
                 on_evidence: Callable[[object, Evidence], None] | None = None):
        """``on_evidence(kf, evidence)``, if given, is called with each keyframe's :class:`Evidence` as it
        is decided (an experiment's hook to judge the same evidence under other settings)."""
        self.p = params
        self.on_evidence = on_evidence or (lambda kf, ev: None)
        self._scans: deque[_Scan] = deque()
        self._pending: list[_Pending] = []

    def add_scan(self, index: int, T_odom_lidar: np.ndarray, points: np.ndarray) -> list:
        if len(points):  # every scan: which ones a keyframe is tested against depends on its own frame
            self._scans.append(_Scan(index, T_odom_lidar, RangeImage(points, self.p.range_image)))
        while self._scans and self._scans[0].index < index - 2 * self.p.reach_frames:
            self._scans.popleft()
        ready = [q for q in self._pending if q.kf.frame_index + self.p.reach_frames <= index]
        return [self._decide(q) for q in ready]

    def add_keyframe(self, kf, heights: np.ndarray | None) -> None:
        """A keyframe, with its points' heights above the local ground (None: no ground known, every point
        may be called dynamic; see :func:`dslam.grids.ground.ground_heights`)."""
        self._pending.append(_Pending(kf, *split_by_height(heights, len(kf.cloud), self.p)))

    def finish(self) -> list:
        """Decide the keyframes still waiting for later scans (end of the data)."""
        return [self._decide(q) for q in list(self._pending)]

    def _decide(self, q: _Pending):
        self._pending.remove(q)
        ev = self._evidence(q)
        self.on_evidence(q.kf, ev)
        q.kf.dynamic = judge(q.kf.cloud, ev, self.p)
        return q.kf

    def _evidence(self, q: _Pending) -> Evidence:
        kf = q.kf
        tested = np.flatnonzero(q.above_ground)  # only these may be called dynamic: the rest need no test
        cloud = kf.cloud[tested]
        p, gap = self.p, [abs(s.index - kf.frame_index) for s in self._scans]
        tests = [(s, slice(None), g) for s, g in zip(self._scans, gap)
                 if p.min_gap_frames <= g <= p.window_frames and g % p.stride_frames == 0]
        if p.far_m is not None:  # far points: the scans of a wider window too
            far = np.flatnonzero(np.einsum("ij,ij->i", cloud, cloud) > p.far_m**2)
            tests += [(s, far, g) for s, g in zip(self._scans, gap)
                      if p.window_frames < g <= p.far_window_frames and g % p.far_stride_frames == 0
                      and len(far)]
        gaps = np.unique(np.array([g for _, _, g in tests], np.int64))
        free = np.zeros(len(tested), np.int32)
        occupied = np.zeros((len(tested), len(gaps)), np.uint8)  # at most two scans a gap: before, after

        # the scans' tests in batches (evidence_many), one for each of the caller's threads
        # (dslam.core.parallel), the points moved into each scan's frame first; counts, so any order
        def evidence(batch):
            moved = [transform_points(inv(s.T_odom_lidar) @ kf.T_odom_lidar, cloud[r]) for s, r, _ in batch]
            return list(zip(batch, evidence_many([s.image for s, _, _ in batch], moved)))

        n = current_threads()
        batches = [b for b in (tests[k::n] for k in range(n)) if b]
        for done in thread_map(evidence, batches):
            for (_, rows, g), (f, o) in done:
                free[rows] += f
                occupied[rows, np.searchsorted(gaps, g)] += o
        return Evidence(tested, free, occupied, gaps, np.flatnonzero(q.follower))


def split_by_height(heights: np.ndarray | None, n: int,
                    p: MotionFilterParams) -> tuple[np.ndarray, np.ndarray]:
    """((n,) bool tested, (n,) bool followers) of a keyframe's n points by their heights over the local
    ground in metres (None: no ground known, every point tested): tested above ``min_height_m``, followers
    above ``follow_above_m`` and not tested."""
    if heights is None:
        return np.ones(n, bool), np.zeros(n, bool)
    tested = heights > p.min_height_m
    low = p.follow_above_m
    return tested, (~tested & (heights > low) if low is not None else np.zeros(n, bool))


@dataclass(frozen=True)
class Geometry:
    """What of a keyframe's judgement its points settle alone, whatever the votes: the clusters of its
    tested points (:func:`~dslam.mapping.clusters.voxel_clusters` at ``cluster_m``, None without the
    cluster vote) and the tested points around each follower (within ``follow_radius_m``). Found once
    (:meth:`of`), it judges the keyframe under every setting with the same cluster size, radius and
    followers (:func:`judge` checks)."""

    tested: np.ndarray  # (T, 3) the tested points, in the keyframe's frame [m]
    clusters: tuple[np.ndarray, int] | None
    around: Neighbourhood
    cluster_m: float | None
    radius_m: float
    followers: np.ndarray

    @classmethod
    def of(cls, cloud: np.ndarray, ev: Evidence, p: MotionFilterParams) -> Geometry:
        tested = cloud[ev.tested]
        return cls(tested, None if p.cluster_m is None else voxel_clusters(tested, p.cluster_m),
                   Neighbourhood(cloud[ev.followers], tested, p.follow_radius_m), p.cluster_m,
                   p.follow_radius_m, ev.followers)

    def fits(self, ev: Evidence, p: MotionFilterParams) -> bool:
        """Whether this geometry is the one :meth:`of` finds for ``ev`` under ``p``."""
        return (self.cluster_m == p.cluster_m and self.radius_m == p.follow_radius_m
                and np.array_equal(self.followers, ev.followers))


def judge(cloud: np.ndarray, ev: Evidence, p: MotionFilterParams,
          geometry: Geometry | None = None) -> np.ndarray:
    """(N,) bool, the dynamic points of a keyframe's ``cloud`` (N, 3) from what the scans told of them:
    a tested point by its own votes, then by its cluster's (:func:`vote_by_cluster`); a follower with the
    tested points around it (:class:`Neighbourhood`); the rest never. ``geometry``: the keyframe's
    :class:`Geometry` under ``p``, if already found."""
    if geometry is not None and not geometry.fits(ev, p):
        raise ValueError("the geometry was found for another cluster size, radius or followers")
    g = Geometry.of(cloud, ev, p) if geometry is None else geometry
    occupied = ev.occupied(p.occupied_min_gap_frames)
    flags = (ev.free >= p.min_votes) & (ev.free > p.occupied_weight * occupied)
    if p.cluster_m is not None:
        flags = vote_by_cluster(g.tested, flags, ev.free, occupied, p.cluster_m,
                                p.cluster_dynamic_share, p.cluster_static_share, g.clusters,
                                p.cluster_keep_points)
    dynamic = np.zeros(len(cloud), bool)
    dynamic[ev.tested] = flags
    dynamic[ev.followers] = g.around.follow(flags)
    return dynamic
