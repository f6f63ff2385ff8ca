"""Loops measured against ground truth: between robots, and along each robot's own path (``intra``).

A ground-truth revisit is a pair of keyframes of two robots closer than ``revisit_m`` (x-y). An accepted
loop is a true positive when its ``T_own_peer`` is within ``tp_trans_m`` and ``tp_yaw_deg`` of the truth.
recall@1 counts the queries (a robot's new keyframe against the keyframes it could match at query time: a
peer's, its own older ones, or a peer's new submap against its own; those with a revisit among them) whose
best match is itself a revisit. Coarse and ICP errors
are medians over candidates at true places.
"""

from __future__ import annotations

import numpy as np

from dslam.core.geometry import inv
from dslam.loops.se2 import from_xyyaw, to_xyyaw, wrap
from dslam.results.records import RobotResult, Run, Truth


def gt_kf_poses(robot: RobotResult, truth: Truth) -> dict[int, np.ndarray]:
    """Ground-truth ``T_world_lidar`` of each of the robot's keyframes, by keyframe id."""
    gw = truth.gt_world
    return {int(k): gw[f] for k, f in zip(robot.keyframes.ids, robot.keyframes.frame_index)}


def true_loops(loops: list, gt_own: dict[int, np.ndarray], gt_peer: dict[int, np.ndarray],
               tp_trans_m: float = 1.5, tp_yaw_deg: float = 3.0) -> list:
    """The loops (:class:`~dslam.loops.pcm.LoopHypothesis`) within ``tp_trans_m`` and ``tp_yaw_deg`` of the
    truth, as accepted loops are scored; ``gt_own`` and ``gt_peer``: ground-truth ``T_world_lidar`` of
    each robot's keyframes by id (:func:`gt_kf_poses`)."""
    return [loop for loop in loops
            if all(e < b for e, b in zip(planar_error(loop.T_own_peer, inv(gt_own[loop.i]) @ gt_peer[loop.j]),
                                         (tp_trans_m, tp_yaw_deg)))]


def planar_error(T_est: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    e = to_xyyaw(inv(T_true) @ T_est)
    return float(np.hypot(e[0], e[1])), float(np.rad2deg(abs(wrap(e[2]))))


def _median_err(errs: list[tuple[float, float]]) -> dict[str, float | None]:
    if not errs:
        return {"trans_m": None, "yaw_deg": None}
    a = np.array(errs)
    return {"trans_m": float(np.median(a[:, 0])), "yaw_deg": float(np.median(a[:, 1]))}


def _score(det, name: str, peers: list[str], gt: dict, revisit_m: float, tp_trans_m: float,
           tp_yaw_deg: float) -> dict:
    """Robot ``name``'s loops with ``peers`` (its own name: its intra-robot loops) against ground truth:
    counts, the candidates' coarse and ICP errors at true places, and its online queries that had a revisit
    (``ok`` of them answered by one)."""
    out = {"candidates": 0, "received": sum(s.peer in peers for s in det.received), "accepted": 0,
           "true_positive": 0, "false_positive": 0, "queries": 0, "ok": 0, "coarse": [], "refined": []}
    own_xy = {k: T[:2, 3] for k, T in gt[name].items()}
    for peer in peers:
        for loop in det.accepted(peer):
            t, y = planar_error(loop.T_own_peer, inv(gt[name][loop.i]) @ gt[peer][loop.j])
            out["accepted"] += 1
            out["true_positive" if t < tp_trans_m and y < tp_yaw_deg else "false_positive"] += 1
    for c in det.candidates:
        if c.peer not in peers:
            continue
        out["candidates"] += 1
        T_true = inv(gt[name][c.own_kf]) @ gt[c.peer][c.peer_kf]
        if np.linalg.norm(T_true[:2, 3]) < revisit_m:
            out["coarse"].append(planar_error(from_xyyaw(c.coarse), T_true))
            if c.refined is not None and c.in_pcm:
                out["refined"].append(planar_error(from_xyyaw(c.refined), T_true))
    for q in det.queries:
        if (q.db if q.robot == name else q.robot) not in peers:
            continue
        known = own_xy if q.db == name else det.peer_grids.get(q.db, {})
        then = [k for k in known if q.db_lo <= k < q.db_hi]  # the keyframes the query could match
        if not then:
            continue
        xy = gt[q.robot][q.kf][:2, 3]
        if np.linalg.norm(np.array([gt[q.db][k][:2, 3] for k in then]) - xy, axis=1).min() < revisit_m:
            out["queries"] += 1
            out["ok"] += q.top is not None and np.linalg.norm(gt[q.db][q.top][:2, 3] - xy) < revisit_m
    return out


def icp_outcomes(run: Run, tp_trans_m: float = 1.5,
                 tp_yaw_deg: float = 3.0) -> list[tuple[bool, bool, float]]:
    """Every candidate a robot refined with ICP: (along its own path, ICP's pose is true: within
    ``tp_trans_m`` and ``tp_yaw_deg`` of the truth, as accepted loops are scored; its ICP fitness)."""
    gt = {n: gt_kf_poses(r, run.truth[n]) for n, r in run.robots.items()}
    out = []
    for name, robot in run.robots.items():
        for c in robot.loops.candidates if robot.loops is not None else []:
            if c.refined is None or c.peer not in gt:
                continue
            t, y = planar_error(c.T_own_peer, inv(gt[name][c.own_kf]) @ gt[c.peer][c.peer_kf])
            out.append((c.peer == name, t < tp_trans_m and y < tp_yaw_deg, float(c.fitness)))
    return out


COUNTS = ("candidates", "received", "accepted", "true_positive", "false_positive")


def _total(scores: list[dict]) -> dict:
    out = {k: sum(s[k] for s in scores) for k in COUNTS}
    queries, ok = sum(s["queries"] for s in scores), sum(s["ok"] for s in scores)
    out["recall_at_1"] = ok / queries if queries else None
    out["queries_with_revisit"] = queries
    out["coarse_err_median"] = _median_err([e for s in scores for e in s["coarse"]])
    out["icp_err_median"] = _median_err([e for s in scores for e in s["refined"]])
    return out


def evaluate_loops(run: Run, revisit_m: float = 5.0, tp_trans_m: float = 1.5,
                   tp_yaw_deg: float = 3.0) -> dict:
    """Inter-robot loops (the top level, with ``per_robot``) and each robot's own loops (``intra``)."""
    robots = run.robots
    if any(n not in run.truth for n in robots):
        return {"note": "no ground truth"}
    gt = {n: gt_kf_poses(robots[n], run.truth[n]) for n in robots}
    inter, intra, per_robot, revisits = [], [], {}, 0
    for name, robot in robots.items():
        det = robot.loops
        if det is None:
            continue
        own_xy = np.array([T[:2, 3] for T in gt[name].values()])
        for peer in det.peers:
            if name < peer:  # count each unordered robot pair's revisits once
                B = np.array([T[:2, 3] for k, T in gt[peer].items() if k in det.peer_grids[peer]])
                if len(own_xy) and len(B):
                    revisits += int((np.linalg.norm(own_xy[:, None] - B[None], axis=2) < revisit_m).sum())
        inter.append(_score(det, name, det.peers, gt, revisit_m, tp_trans_m, tp_yaw_deg))
        intra.append(_score(det, name, [name], gt, revisit_m, tp_trans_m, tp_yaw_deg))
        per_robot[name] = {k: inter[-1][k] for k in COUNTS}
        per_robot[name]["intra"] = {k: intra[-1][k] for k in COUNTS}
    out = {"gt_revisits": revisits, **_total(inter), "per_robot": per_robot, "intra": _total(intra)}
    timing = {}
    for key in ("descriptor", "query", "verify", "icp"):
        vals = [v for r in robots.values() if r.loops for v in r.loops.timing_ms.get(key, [])]
        timing[f"{key}_ms_median"] = float(np.median(vals)) if vals else None
    out["timing"] = timing
    return out
