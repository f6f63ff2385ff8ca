"""A results folder on disk: each robot's result under ``robots/<robot>/``, ground truth under
``truth/<robot>.npz`` (evaluation only), the bus log in ``messages.csv`` (see docs/outputs.md).

Arrays go to ``.npz`` (read with ``allow_pickle=False``), small typed records to exact JSON
(:mod:`dslam.results.codec`). A team of robot processes writes one such folder per robot, so
:func:`read_run` accepts a folder with ``robots/`` or a folder of such folders.
"""

from __future__ import annotations

import csv
import json
import logging
import zipfile
import zlib
from pathlib import Path

import numpy as np

from dslam.comm.bus import Record, Status
from dslam.core.errors import DataError
from dslam.grids.heightgrid import HeightGrid
from dslam.mapping.global_map import Anchor, GlobalMapParams
from dslam.mapping.height_map import HeightRaster
from dslam.results.codec import from_json, to_json
from dslam.results.records import BackendResult, Keyframes, LoopsResult, MapResult, RobotResult, Run, Truth

log = logging.getLogger(__name__)
ROBOTS, TRUTH, MESSAGES, RUN_INFO = "robots", "truth", "messages.csv", "run.json"


def _npz(path: Path, compressed: bool = False, **arrays) -> None:
    """Arrays to ``path``; grids (mostly unknown cells) and maps are compressed: a third of the size
    on the demo run, for 1-2 s a robot."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        (np.savez_compressed if compressed else np.savez)(f, **arrays)


def _load(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, zlib.error) as e:
        raise DataError(f"{path}: cannot read ({e})") from e


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise DataError(f"{path}: cannot read ({e})") from e


# -- grids and maps as flat arrays -------------------------------------------------------------------
def _grids_arrays(prefix: str, grids: dict[int, HeightGrid]) -> dict[str, np.ndarray]:
    keys = list(grids)
    if not keys:
        return {f"{prefix}.ids": np.zeros(0, np.int64)}
    return {f"{prefix}.ids": np.array(keys, np.int64),
            f"{prefix}.heights": np.stack([grids[k].heights for k in keys]),
            f"{prefix}.free": np.stack([grids[k].free for k in keys]),
            f"{prefix}.cell_m": np.array([grids[k].cell_m for k in keys])}


def _grids_from(prefix: str, z: dict) -> dict[int, HeightGrid]:
    ids = z[f"{prefix}.ids"]
    if not len(ids):
        return {}
    h, f, c = z[f"{prefix}.heights"], z[f"{prefix}.free"], z[f"{prefix}.cell_m"]
    return {int(k): HeightGrid(h[n], f[n], float(c[n])) for n, k in enumerate(ids)}


def _map_arrays(m: MapResult) -> dict[str, np.ndarray]:
    keys = list(m.anchors)
    anchors = [m.anchors[k] for k in keys]
    rules = list(dict.fromkeys(r for a in anchors for r in a.reasons))  # in the order the rules ran
    out = {"robot": np.array([k[0] for k in keys], dtype=str),
           "kf": np.array([k[1] for k in keys], np.int64),
           "sizes": np.array([len(a.cm) for a in anchors], np.int64),
           "points_cm": np.concatenate([a.cm for a in anchors]) if anchors else np.zeros((0, 3), np.int16),
           "T": np.array([a.T_shared_kf if a.T_shared_kf is not None else np.full((4, 4), np.nan)
                          for a in anchors]).reshape(-1, 4, 4),
           "has_labels": np.array([a.labels is not None for a in anchors], bool),
           "rules": np.array(rules, str)}
    if any(a.labels is not None for a in anchors):
        out["labels"] = np.concatenate([
            a.labels if a.labels is not None else np.zeros(len(a.cm), np.uint8) for a in anchors
        ])
    for r in rules:
        out[f"rule.{r}.has"] = np.array([r in a.reasons for a in anchors], bool)
        out[f"rule.{r}"] = np.concatenate([a.reasons.get(r, np.zeros(len(a.cm), bool)) for a in anchors])
    if m.raster is not None:
        out["raster.heights"], out["raster.origin_xy"] = m.raster.heights, m.raster.origin_xy
        out["raster.cell_m"] = np.array(m.raster.cell_m)
        out["raster.free_robots"] = np.array(list(m.raster.free_by), str)
        for r, free in m.raster.free_by.items():
            out[f"raster.free.{r}"] = free
    return out


def _map_from(z: dict, meta: dict) -> MapResult:
    ends = np.cumsum(z["sizes"])
    starts = ends - z["sizes"]
    anchors = {}
    # float32 metres in results written before issue 19
    cm = z["points_cm"] if "points_cm" in z else Anchor.of_points(z["points"]).cm
    for n, (robot, kf) in enumerate(zip(z["robot"], z["kf"])):
        s = slice(int(starts[n]), int(ends[n]))
        a = Anchor(cm[s], None, z["labels"][s] if z["has_labels"][n] else None)
        a.reasons = {str(r): z[f"rule.{r}"][s] for r in z["rules"] if z[f"rule.{r}.has"][n]}
        if not np.isnan(z["T"][n]).any():
            a.place(z["T"][n])
        anchors[(str(robot), int(kf))] = a
    raster = None
    if "raster.heights" in z:
        raster = HeightRaster(z["raster.heights"],
                              {str(r): z[f"raster.free.{r}"] for r in z["raster.free_robots"]},
                              z["raster.origin_xy"], float(z["raster.cell_m"]))
    return MapResult(GlobalMapParams(**meta["params"]), anchors, raster, meta["retransformed"],
                     meta["update_ms"], meta["memory_bytes"])


# -- a robot -----------------------------------------------------------------------------------------
def write_robot(folder: str | Path, r: RobotResult) -> Path:
    """Write ``r`` into ``folder/robots/<name>/``; returns that folder."""
    d = Path(folder) / ROBOTS / r.name
    d.mkdir(parents=True, exist_ok=True)
    kf = r.keyframes
    est_ids = sorted(r.estimate)
    _npz(d / "trajectory.npz", times=r.times, odometry=r.odometry, corrected=r.corrected, kf_ids=kf.ids,
         kf_frame_index=kf.frame_index, kf_t=kf.t, kf_T=kf.T_odom_lidar, kf_has_gnss=kf.has_gnss,
         est_ids=np.array(est_ids, np.int64),
         est_T=np.array([r.estimate[k] for k in est_ids]).reshape(-1, 4, 4))
    meta = {"name": r.name, "reference": r.reference, "T_reference_own": to_json(r.T_reference_own),
            "counters": r.counters, "stages_s": r.stages_s, "stages_cpu_s": r.stages_cpu_s,
            "submap_bytes": r.submap_bytes, "extra": r.extra,
            "parts": {"backend": r.backend is not None, "loops": r.loops is not None,
                      "map": r.map is not None}}
    if r.backend is not None:
        b = r.backend
        meta["backend"] = {"kind": b.kind, "step_ms": b.step_ms, "step_keyframes": b.step_keyframes}
        (d / "backend_events.json").write_text(json.dumps(to_json(b.events)))
    if r.loops is not None:
        lp = r.loops
        (d / "loops.json").write_text(json.dumps(to_json({
            "candidates": lp.candidates, "queries": lp.queries, "pcm_loops": lp.pcm_loops,
            "pcm_accepted": lp.pcm_accepted, "own_poses": lp.own_poses, "peer_poses": lp.peer_poses,
            "timing_ms": lp.timing_ms, "received": lp.received})))
        arrays = _grids_arrays("own", lp.own_grids)
        for n, grids in enumerate(lp.peer_grids.values()):
            arrays |= _grids_arrays(f"peer{n}", grids)
        arrays["peers"] = np.array(list(lp.peer_grids), str)
        _npz(d / "grids.npz", compressed=True, **arrays)
    if r.map is not None:
        m = r.map
        meta["map"] = {"params": m.params.model_dump(), "retransformed": m.retransformed,
                       "update_ms": m.update_ms, "memory_bytes": m.memory_bytes}
        _npz(d / "map.npz", compressed=True, **_map_arrays(m))
    (d / "result.json").write_text(json.dumps(meta, indent=1))  # last: a folder with it is complete
    return d


def read_robot(d: str | Path) -> RobotResult:
    """A robot's result from its folder; a missing or damaged part is a :class:`DataError` naming it."""
    d = Path(d)
    try:
        return _read_robot(d)
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as e:
        raise DataError(f"{d}: malformed result ({type(e).__name__}: {e})") from e


def _read_robot(d: Path) -> RobotResult:
    meta = _read_json(d / "result.json")
    z = _load(d / "trajectory.npz")
    kf = Keyframes(z["kf_ids"], z["kf_frame_index"], z["kf_t"], z["kf_T"], z["kf_has_gnss"])
    r = RobotResult(meta["name"], meta["reference"], z["times"], z["odometry"], z["corrected"], kf,
                    {int(k): T for k, T in zip(z["est_ids"], z["est_T"])}, from_json(meta["T_reference_own"]),
                    meta["counters"], meta["stages_s"], meta["submap_bytes"], extra=meta["extra"],
                    stages_cpu_s=meta.get("stages_cpu_s", {}))  # absent before issue 16
    if meta["parts"]["backend"]:
        b = meta["backend"]
        r.backend = BackendResult(b["kind"], b["step_ms"], b["step_keyframes"],
                                  from_json(_read_json(d / "backend_events.json")))
    if meta["parts"]["loops"]:
        j = from_json(_read_json(d / "loops.json"))
        for q in j["queries"]:  # a query of an older result: against the robot's own keyframes
            q.db = meta["name"] if q.db is None else q.db
        g = _load(d / "grids.npz")
        peer_grids = {str(p): _grids_from(f"peer{n}", g) for n, p in enumerate(g["peers"])}
        r.loops = LoopsResult(j["candidates"], j["queries"], j["pcm_loops"], j["pcm_accepted"],
                              {int(k): v for k, v in j["own_poses"].items()},
                              {p: {int(k): v for k, v in d_.items()} for p, d_ in j["peer_poses"].items()},
                              _grids_from("own", g), peer_grids, j["timing_ms"],
                              j.get("received", []))  # absent before issue 19's shared loops
    if meta["parts"]["map"]:
        r.map = _map_from(_load(d / "map.npz"), meta["map"])
    return r


# -- truth, messages, the run ------------------------------------------------------------------------
def write_truth(folder: str | Path, name: str, truth: Truth) -> None:
    _npz(Path(folder) / TRUTH / f"{name}.npz", T_world_start=truth.T_world_start, gt_poses=truth.gt_poses,
         base=np.array(truth.base))


def write_messages(path: str | Path, records: list[Record]) -> Path:
    """Every message on the bus: seq, topic, sender, receiver, bytes, times (s), status."""
    path = Path(path)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["seq", "topic", "sender", "receiver", "bytes", "t_sent", "t_delivered", "status"])
        for r in records:
            w.writerow([r.seq, r.topic, r.sender, r.receiver, r.bytes, repr(r.t_sent),
                        "" if r.t_delivered is None else repr(r.t_delivered), r.status.value])
    return path


def read_messages(path: str | Path) -> list[Record]:
    path = Path(path)
    if not path.exists():
        return []
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    try:
        return [Record(int(r["seq"]), r["topic"], r["sender"], r["receiver"], int(r["bytes"]),
                       float(r["t_sent"]), float(r["t_delivered"]) if r["t_delivered"] else None,
                       Status(r["status"])) for r in rows]
    except (KeyError, ValueError) as e:
        raise DataError(f"{path}: malformed message log ({e})") from e


def write_run_info(folder: str | Path, info: dict) -> None:
    (Path(folder) / RUN_INFO).write_text(json.dumps(info, indent=1))


def _run_folders(folder: Path) -> list[Path]:
    if (folder / ROBOTS).is_dir():
        return [folder]
    return sorted(p for p in folder.iterdir() if (p / ROBOTS).is_dir())


def read_run(folder: str | Path, robots: list[str] | None = None) -> Run:
    """Every robot result, truth and message log under ``folder``: one run, or a team of robot folders
    (``dslam team``). ``robots`` (the config's, in its order) keeps only those and orders them; without
    it, ``run.json``'s order. A robot whose result cannot be read is left out, with its reason in
    ``run.info["unreadable"]``; a folder with no readable result at all is a :class:`DataError`.

    A networked robot logs the messages it sends (receiver ``*``) and those it receives; the run's
    messages are the received ones, each copy once, as an in-process bus records its deliveries (its
    own log holds no ``*``), so the bandwidth section means the same in both."""
    folder = Path(folder)
    run = Run({}, {}, [], _read_json(folder / RUN_INFO) if (folder / RUN_INFO).exists() else {})
    folders = _run_folders(folder)
    unreadable = {}
    for f in folders:
        for d in sorted((f / ROBOTS).iterdir()):
            if robots is not None and d.name not in robots:
                continue
            if not (d / "result.json").exists():
                unreadable[d.name] = "no result.json (the robot did not finish)"
                continue
            try:
                r = read_robot(d)
            except DataError as e:
                unreadable[d.name] = str(e)
                continue
            run.robots[r.name] = r
        for t in sorted((f / TRUTH).glob("*.npz")) if (f / TRUTH).is_dir() else []:
            z = _load(t)
            run.truth[t.stem] = Truth(z["T_world_start"], z["gt_poses"], str(z["base"]))
        records = read_messages(f / MESSAGES)
        run.messages += [m for m in records if m.receiver != "*"]
    for name, why in unreadable.items():
        log.warning("%s: left out of the evaluation: %s", name, why)
    run.info["unreadable"] = unreadable
    order = robots if robots is not None else run.info.get("robots", [])
    run.robots = {n: run.robots[n] for n in sorted(run.robots, key=lambda n: (n not in order, order.index(n)
                                                                         if n in order else 0, n))}
    if not run.robots:
        why = "; ".join(f"{n}: {w}" for n, w in unreadable.items())
        raise DataError(f"{folder}: no robot results ({why or f'expected {ROBOTS}/<robot>/result.json'})")
    return run
