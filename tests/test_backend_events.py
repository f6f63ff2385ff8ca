"""The back-end inputs as events: every kind is replayed, to the call that recorded it."""

import dataclasses
import inspect
import typing

import numpy as np
import pytest

from dslam.backend import events
from dslam.backend.events import (
    BackendEvent,
    KeyframeAdded,
    LoopAdded,
    LoopRemoved,
    OwnLoopAdded,
    PeerGnssAdded,
)
from dslam.backend.global_graph import GlobalGraph, GlobalParams
from dslam.backend.graph import PoseGraphBackend
from dslam.backend.replay import replay
from dslam.backend.sliding_window import SlidingWindow, SlidingWindowParams
from dslam.core.geometry import inv, se2_to_T
from dslam.core.gnss import GnssObs
from tests.helpers import two_robot_graph

# the back-end call that records each event (and that replay makes of it)
CALLS = {KeyframeAdded: "add_keyframe", LoopAdded: "add_loop", OwnLoopAdded: "add_own_loop",
         PeerGnssAdded: "add_peer_gnss", LoopRemoved: "remove_loop"}
EVENT_TYPES = typing.get_args(BackendEvent)


class Recorder:
    """Stands in for a back end: records every call made to it as (name, args, kwargs)."""

    def __init__(self):
        self.calls = []

    def __getattr__(self, name):
        return lambda *args, **kwargs: self.calls.append((name, args, kwargs))


def test_every_event_class_is_a_backend_event_with_a_call():
    classes = {c for _, c in inspect.getmembers(events, dataclasses.is_dataclass)
               if c.__module__ == events.__name__}
    assert classes == set(EVENT_TYPES) == set(CALLS)


@pytest.mark.parametrize("cls", EVENT_TYPES, ids=lambda c: c.__name__)
def test_replay_dispatches_every_event_type(cls):
    """Each field, a distinct sentinel, reaches the parameter of the same name of the back-end call."""
    fields = {f.name: object() for f in dataclasses.fields(cls)}
    backend = Recorder()
    assert replay([cls(**fields)], backend) is backend
    [(name, args, kwargs)] = backend.calls
    assert name == CALLS[cls]
    bound = inspect.signature(getattr(PoseGraphBackend, name)).bind(None, *args, **kwargs).arguments
    bound.pop("self")
    assert bound.keys() == fields.keys() and all(bound[n] is v for n, v in fields.items())


def test_replay_refuses_what_is_not_an_event():
    with pytest.raises(ValueError, match="unknown back-end event"):
        replay([("keyframe", 0, np.eye(4), None)], Recorder())  # the tuples of old


def _same(a, b) -> bool:
    return type(a) is type(b) and all(getattr(a, f.name) is getattr(b, f.name) for f in dataclasses.fields(a))


def test_a_back_end_records_every_kind_and_a_replay_records_the_same():
    own, _, peer_world, peer_odom = two_robot_graph(16)
    T_enu_own, rng = se2_to_T(120.0, -45.0, 0.7, 3.0), np.random.default_rng(0)
    sigma = np.array([0.03, 0.03, 0.06])

    def fix(T):
        return GnssObs((T_enu_own @ T)[:3, 3] + rng.normal(0, sigma), sigma)

    sw = SlidingWindow(SlidingWindowParams(window_keyframes=8, global_pass=False))
    for k, T in enumerate(own):
        j = len(own) - 1 - k
        sw.add_keyframe(k, T, fix(T) if k % 2 else None)
        sw.add_peer_gnss("r1", peer_odom[j], fix(peer_world[j]))
        if k in (3, 9):
            sw.add_loop("r1", k, peer_odom[j], inv(T) @ peer_world[j], j=j, loop_id=("r1", k, j))
        if k == 12:
            sw.add_own_loop(2, 12, inv(own[2]) @ T, loop_id=("r0", 2, 12))
    assert sw.remove_loop(("r1", 9, 6)) and not sw.remove_loop(("r1", 3, 12))  # the second left the window
    assert {type(e) for e in sw.inputs} == set(EVENT_TYPES)
    again = replay(sw.inputs, GlobalGraph(GlobalParams()))
    assert len(again.inputs) == len(sw.inputs) and all(map(_same, sw.inputs, again.inputs))
    assert len(again.step_ms) == len(sw.step_ms) + 1  # the global graph still holds the loop sw marginalised

