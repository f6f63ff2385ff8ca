"""Exact JSON for the small typed records of a result (candidates, queries, PCM hypotheses, back-end
events): dataclasses by registered name, numpy arrays with dtype and shape, tuples kept as tuples.

Python's JSON writes a float as its shortest round-trip repr, so a float64 read back is the same number;
nothing is evaluated or unpickled on reading, and an unknown record type is a :class:`DataError`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, get_args

import numpy as np

from dslam.backend.events import BackendEvent
from dslam.core.errors import DataError
from dslam.core.gnss import GnssFix, GnssObs
from dslam.loops.detector import Candidate, Query, SharedLoop
from dslam.loops.pcm import LoopHypothesis

TYPES: dict[str, type] = {t.__name__: t for t in (Candidate, Query, SharedLoop, LoopHypothesis, GnssFix,
                                                   GnssObs, *get_args(BackendEvent))}


def _query_v1(f: dict) -> dict:
    """A :class:`Query` as results before issue 19 wrote it: a peer's submap (or, under the robot's own name,
    its new keyframe) against the robot's keyframes below ``db_size``. ``db`` is the robot itself, which the
    reader fills in (:func:`dslam.results.store.read_robot`)."""
    return {"robot": f["peer"], "kf": f["peer_kf"], "db": None, "top": f["top_own_kf"], "score": f["score"],
            "db_lo": 0, "db_hi": f["db_size"]}


UPGRADES = {("Query", "db_size"): _query_v1}  # (record type, a field only its older form has) -> upgrade


def to_json(x: Any) -> Any:
    """A JSON-ready tree of ``x`` (registered dataclasses, arrays, tuples, lists, dicts, scalars)."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        name = type(x).__name__
        if name not in TYPES:
            raise TypeError(f"{name} is not a registered result record")
        return {"__type__": name, **{f.name: to_json(getattr(x, f.name)) for f in dataclasses.fields(x)}}
    if isinstance(x, np.ndarray):
        return {"__nd__": x.tolist(), "dtype": str(x.dtype), "shape": list(x.shape)}
    if isinstance(x, tuple):
        return {"__tuple__": [to_json(v) for v in x]}
    if isinstance(x, list):
        return [to_json(v) for v in x]
    if isinstance(x, dict):
        return {str(k): to_json(v) for k, v in x.items()}
    if isinstance(x, np.generic):
        return x.item()
    return x


def from_json(x: Any) -> Any:
    """The inverse of :func:`to_json`."""
    if isinstance(x, list):
        return [from_json(v) for v in x]
    if not isinstance(x, dict):
        return x
    if "__nd__" in x:
        return np.array(x["__nd__"], dtype=x["dtype"]).reshape(x["shape"])
    if "__tuple__" in x:
        return tuple(from_json(v) for v in x["__tuple__"])
    if "__type__" in x:
        cls = TYPES.get(x["__type__"])
        if cls is None:
            raise DataError(f"unknown result record type {x['__type__']!r}")
        fields = {k: from_json(v) for k, v in x.items() if k != "__type__"}
        for (name, old_field), upgrade in UPGRADES.items():
            if name == x["__type__"] and old_field in fields:
                fields = upgrade(fields)
        return cls(**fields)
    return {k: from_json(v) for k, v in x.items()}
