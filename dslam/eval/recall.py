"""Offline place-recognition comparison and the PCM outlier-injection test, against ground truth.

``recall_offline`` asks, for every submap a robot received that has a revisit among its own keyframes,
whether the best match in the database of all its own keyframes is a revisit, for each descriptor on the
same queries, with the detector's own thresholds (a query without an answer counts as a miss).
``pcm_outlier_test`` re-runs PCM on a robot's true loops mixed with random wrong loops.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dslam.core.geometry import inv
from dslam.eval.loops import gt_kf_poses, planar_error, true_loops
from dslam.loops.detector import LoopParams, PlaceDescriptor, best_match
from dslam.loops.pcm import LoopHypothesis, Pcm, PcmParams, cycle_error
from dslam.loops.se2 import from_xyyaw, to_xyyaw
from dslam.place.database import DescriptorDB, make_recognizer
from dslam.results.records import Run


def _answers(run: Run, rec, params: LoopParams, revisit_m: float, revisits_only: bool):
    """Every submap a robot received, answered by ``best_match`` against the database of all its own
    keyframes: yields (match or None, the answer lies within ``revisit_m`` of the query, the query has a
    revisit). With ``revisits_only``, queries without a revisit are skipped."""
    for robot in run.robots.values():
        det = robot.loops
        if det is None or robot.name not in run.truth:
            continue
        own_gt = {k: T[:2, 3] for k, T in gt_kf_poses(robot, run.truth[robot.name]).items()}
        db = DescriptorDB(rec)
        for k, grid in det.own_grids.items():
            db.add(k, rec.describe(grid))
        own_xy = np.array([own_gt[k] for k in own_gt])
        for peer, grids in det.peer_grids.items():
            peer_gt = {k: T[:2, 3] for k, T in gt_kf_poses(run.robots[peer], run.truth[peer]).items()}
            for j, grid in grids.items():
                revisit = bool(np.linalg.norm(own_xy - peer_gt[j], axis=1).min() < revisit_m)
                if revisits_only and not revisit:
                    continue
                found = best_match(rec, db, rec.describe(grid), params)
                m = found[0] if found is not None else None
                near = m is not None and bool(np.linalg.norm(own_gt[m.key] - peer_gt[j]) < revisit_m)
                yield m, near, revisit


def recall_offline(run: Run, revisit_m: float = 5.0, base: LoopParams = LoopParams(),
                   descriptors: tuple[PlaceDescriptor, ...] = tuple(PlaceDescriptor)) -> dict:
    """recall@1 offline (module docstring) of each of ``descriptors``, by its name."""
    out = {}
    for desc_kind in descriptors:
        params = base.model_copy(update={"descriptor": desc_kind, "min_score": None})
        rec = make_recognizer(desc_kind.value, params.ring, params.scan_context)
        answers = [true for _, true, _ in _answers(run, rec, params, revisit_m, revisits_only=True)]
        # no verified answer counts as a miss
        out[desc_kind.value] = {"recall_at_1": float(np.mean(answers)) if answers else None,
                                "queries": len(answers)}
    return out


def pcm_outlier_test(run: Run, params: PcmParams, ratio: float = 0.3, seed: int = 0, tp_trans_m: float = 1.5,
                     tp_yaw_deg: float = 3.0, intra_min_travel_m: float = 0.0) -> dict:
    """Inject ``ratio`` x (true loops) random wrong loops into each robot pair's loops and re-run PCM
    (with the run's PCM ``params``); the robots' own loops likewise, reported under ``intra``. A wrong own
    loop is drawn as the robot's detector would meet one: between a keyframe and an older one at least
    ``intra_min_travel_m`` back along the path, and it reaches PCM only if it agrees with the odometry
    between them (:meth:`Pcm.agrees_with_odometry`, the detector's gate); ``stopped_by_odometry`` counts
    those the gate stopped."""
    rng = np.random.default_rng(seed)
    tally = {False: _Tally(), True: _Tally()}  # by intra
    for robot in run.robots.values():
        det = robot.loops
        if det is None:
            continue
        gt_own = gt_kf_poses(robot, run.truth[robot.name])
        travel = _path_travel(det.own_poses)
        for peer, pcm_loops in det.pcm_loops.items():
            intra = peer == robot.name
            gt_peer = gt_own if intra else gt_kf_poses(run.robots[peer], run.truth[peer])
            peer_poses = det.own_poses if intra else det.peer_poses[peer]
            true = true_loops(pcm_loops, gt_own, gt_peer, tp_trans_m, tp_yaw_deg)
            draw = _own_pair_drawer(travel, intra_min_travel_m) if intra else _peer_pair_drawer(
                list(det.own_poses), list(peer_poses))
            n_out = int(round(ratio * len(true))) if draw is not None else 0
            fresh = Pcm(params)
            outliers = []
            for _ in range(n_out):
                i, j = draw(rng)
                wrong = to_xyyaw(inv(gt_own[i]) @ gt_peer[j]) + np.r_[
                    rng.uniform(3, 20, 2) * rng.choice([-1, 1], 2), rng.uniform(-np.pi, np.pi)]
                loop = LoopHypothesis(i, j, from_xyyaw(wrong), det.own_poses[i], peer_poses[j])
                if intra and not fresh.agrees_with_odometry(loop, travel[j] - travel[i]):
                    tally[intra].stopped_by_odometry += 1
                    continue
                outliers.append(loop)
            mixed = [(loop, True) for loop in true] + [(loop, False) for loop in outliers]
            order = rng.permutation(len(mixed))
            for k in order:
                fresh.add(mixed[k][0])
            kept = fresh.accepted_loops_ids()
            is_true = [mixed[k][1] for k in order]
            t = tally[intra]
            t.injected += n_out
            peer_travel = travel if intra else _path_travel(peer_poses)
            t.accepted += [_described(fresh.loops[v], robot.name, peer, true, gt_own, gt_peer, travel,
                                      peer_travel) for v in sorted(kept) if not is_true[v]]
            t.true_loops += len(true)
            t.true_kept += sum(1 for v in kept if is_true[v])

    def report(t: _Tally):
        return {"ratio": ratio, "true_loops": t.true_loops, "injected": t.injected,
                "outliers_accepted": len(t.accepted), "accepted_outliers": t.accepted,
                "true_kept_share": t.true_kept / t.true_loops if t.true_loops else None}

    intra = {**report(tally[True]), "stopped_by_odometry": tally[True].stopped_by_odometry}
    return {**report(tally[False]), "intra": intra}


@dataclass
class _Tally:
    """What the outlier test counts for one kind of loop (between robots, or own)."""

    injected: int = 0
    true_loops: int = 0
    true_kept: int = 0
    stopped_by_odometry: int = 0  # own loops only: the detector's odometry gate stopped them
    accepted: list[dict] = field(default_factory=list)  # the outliers PCM accepted (:func:`_described`)


def _described(loop: LoopHypothesis, robot: str, peer: str, true: list[LoopHypothesis], gt_own: dict,
               gt_peer: dict, own_travel: dict[int, float], peer_travel: dict[int, float]) -> dict:
    """An accepted outlier: its keyframes; how far it is off the truth (m, deg; ``gt_own``, ``gt_peer``:
    ground-truth ``T_world_lidar`` by keyframe); from the nearest true loop of its set, the distance the
    cycle with it covers (``cycle_to_nearest_true_m``, what PCM weighs the drift by) and the path on both
    robots, added (``path_to_nearest_true_m``, from the keyframes' path lengths in ``own_travel`` and
    ``peer_travel``: a peer's is added up over the submaps received)."""
    off_m, off_deg = planar_error(loop.T_own_peer, inv(gt_own[loop.i]) @ gt_peer[loop.j])
    cycle = min((cycle_error(loop, t)[1] for t in true), default=None)
    path = min((abs(own_travel[loop.i] - own_travel[t.i]) + abs(peer_travel[loop.j] - peer_travel[t.j])
                for t in true), default=None)
    return {"robot": robot, "peer": peer, "own_kf": loop.i, "peer_kf": loop.j, "off_m": off_m,
            "off_deg": off_deg, "cycle_to_nearest_true_m": cycle, "path_to_nearest_true_m": path}


def _path_travel(own_poses: dict[int, np.ndarray]) -> dict[int, float]:
    """Path length (m) at each own keyframe, in keyframe order, as the detector adds it up."""
    out, last = {}, None
    for k in sorted(own_poses):
        out[k] = 0.0 if last is None else out[last] + float(np.linalg.norm(own_poses[k][:3, 3]
                                                                           - own_poses[last][:3, 3]))
        last = k
    return out


def _own_pair_drawer(travel: dict[int, float], min_travel_m: float):
    """A draw of (older, newer) own keyframes at least ``min_travel_m`` apart along the path: the newer one
    uniform among those with any such older one, then the older one uniform among those (None: no pair)."""
    keys = sorted(travel)
    at = np.array([travel[k] for k in keys])
    # for each keyframe, how many keyframes lie at least min_travel_m before it (a prefix of the path)
    before = np.searchsorted(at, at - min_travel_m, side="right")
    newer = np.flatnonzero(before > 0)
    if len(newer) == 0:
        return None

    def draw(rng) -> tuple[int, int]:
        j = newer[rng.integers(len(newer))]
        return keys[rng.integers(before[j])], keys[j]

    return draw


def _peer_pair_drawer(own_ids: list[int], peer_ids: list[int]):
    """A draw of (own, peer) keyframes, each uniform."""
    def draw(rng) -> tuple[int, int]:
        return own_ids[rng.integers(len(own_ids))], peer_ids[rng.integers(len(peer_ids))]

    return draw


def pr_data(run: Run, revisit_m: float = 5.0, base: LoopParams = LoopParams()) -> dict:
    """Per descriptor, every received submap's answer among the robot's own keyframes as the detector
    gives it (top-k by descriptor score, then RING's alignment check; any score admitted): ``score`` of
    the answer (-1 without one), ``true`` (it lies within ``revisit_m`` of the query's place) and
    ``revisit`` (the query has a revisit at all). Sweeping a threshold on the score gives precision and
    recall as the online detector's ``min_score`` would."""
    out = {}
    for desc_kind in PlaceDescriptor:
        params = base.model_copy(update={"descriptor": desc_kind, "min_score": -1.0})
        rec = make_recognizer(desc_kind.value, params.ring, params.scan_context)
        rows = {"score": [], "true": [], "revisit": []}
        for m, true, revisit in _answers(run, rec, params, revisit_m, revisits_only=False):
            rows["score"].append(float(m.score) if m is not None else -1.0)
            rows["true"].append(true)
            rows["revisit"].append(revisit)
        out[desc_kind.value] = rows
    return out


def pr_curve(rows: dict, thresholds: np.ndarray | None = None) -> dict:
    """Precision and recall against the score threshold, from :func:`pr_data` rows."""
    s, t, r = (np.asarray(rows[k]) for k in ("score", "true", "revisit"))
    if thresholds is None:
        thresholds = np.unique(s)[::-1] if len(s) else np.zeros(0)
    prec, rec = [], []
    n_rev = max(int(r.sum()), 1)
    for thr in thresholds:
        sel = s >= thr
        tp = int((sel & t).sum())
        prec.append(tp / max(int(sel.sum()), 1))
        rec.append(tp / n_rev)
    return {"threshold": list(map(float, thresholds)), "precision": prec, "recall": rec}
