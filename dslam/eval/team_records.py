"""What a run's robots agreed on, as records that need no ground truth: each robot's place in the shared
frame (``frames.json``), every accepted loop (``loops.csv``), and the loop counts of the tables. On a
real deployment these are the product: the robots in one frame, and the loops that put them there.

Frames are ``T_<to>_<from>`` (4x4, metres); the shared frame is the reference robot's odometry frame.
Times are seconds on each robot's own clock (0 at its first frame).
"""

from __future__ import annotations

import numpy as np

from dslam.loops.se2 import to_xyyaw
from dslam.results.records import Run

#: the columns of ``loops.csv``, in order
LOOP_COLUMNS = ("robot", "peer", "kind", "robot_kf", "peer_kf", "robot_t_s", "peer_t_s", "x_m", "y_m",
                "z_m", "yaw_rad", "icp_fitness")


def frames_record(run: Run) -> dict:
    """``frames.json``: the reference robot, and per robot its ``T_<reference>_<robot>`` (null until it
    joined), when it joined (s, its clock), over how many links and through which first robot."""
    ref, out = run.reference, {}
    for name, r in run.robots.items():
        T = r.T_reference_own
        out[name] = {f"T_{ref}_{name}": None if T is None else np.asarray(T).tolist(),
                     "joined_at_s": r.counters.get("joined_shared_frame_at_s"),
                     "hops": r.counters.get("shared_frame_hops"), "via": r.counters.get("shared_frame_via")}
    return {"reference": ref, "robots": out}


def _kf_times(run: Run) -> dict[str, dict[int, float]]:
    return {n: dict(zip(r.keyframes.ids.tolist(), r.keyframes.t.tolist())) for n, r in run.robots.items()}


def accepted_loops(run: Run) -> list[dict]:
    """Every loop PCM accepted, robot by robot, as rows of :data:`LOOP_COLUMNS`. ``kind`` is ``intra`` for
    a loop along the robot's own path (``peer`` is then the robot itself), ``inter`` between robots; the
    relative pose is ``T_<robot kf>_<peer kf>`` (x, y, z, yaw: loops from 2.5D grids are planar); a peer
    keyframe's time is blank when the peer is not in this run's results (a robot process on its own)."""
    times, rows = _kf_times(run), []
    for name, r in run.robots.items():
        det = r.loops
        if det is None:
            continue
        # the ICP fitness of the candidate each loop came from (the last one tried on that pair), ours or,
        # for a loop a peer verified, the peer's
        fitness = {(c.own_kf, c.peer, c.peer_kf): c.fitness for c in det.candidates if c.in_pcm}
        fitness |= {(s.own_kf, s.peer, s.peer_kf): s.fitness for s in det.received}
        for peer in det.sources(name):
            for loop in det.accepted(peer):
                i, j, T = int(loop.i), int(loop.j), loop.T_own_peer
                x, y, yaw = to_xyyaw(T)
                rows.append({
                    "robot": name, "peer": peer, "kind": "intra" if peer == name else "inter",
                    "robot_kf": i, "peer_kf": j, "robot_t_s": times[name].get(i),
                    "peer_t_s": times.get(peer, {}).get(j), "x_m": float(x), "y_m": float(y),
                    "z_m": float(T[2, 3]), "yaw_rad": float(yaw), "icp_fitness": fitness.get((i, peer, j))})
    return rows


def loop_counts(run: Run) -> dict:
    """``summary.json`` -> ``loops`` without ground truth: candidates found and loops accepted, over the team
    and ``per_robot``, between robots at the top level and along each robot's own path under ``intra``
    (the scored counts, ``true_positive`` and the rest, need ground truth: :mod:`dslam.eval.loops`)."""
    per_robot = {}
    for name, r in run.robots.items():
        det = r.loops
        if det is None:
            continue
        inter = {"candidates": sum(c.peer != name for c in det.candidates), "received": len(det.received),
                 "accepted": sum(len(det.accepted(p)) for p in det.sources(name)[1:])}
        intra = {"candidates": sum(c.peer == name for c in det.candidates),
                 "accepted": len(det.accepted(name))}
        per_robot[name] = {**inter, "intra": intra}
    total = {k: sum(v[k] for v in per_robot.values()) for k in ("candidates", "received", "accepted")}
    intra = {k: sum(v["intra"][k] for v in per_robot.values()) for k in ("candidates", "accepted")}
    return {"note": "no ground truth: loops counted, not scored", **total, "per_robot": per_robot,
            "intra": intra}
