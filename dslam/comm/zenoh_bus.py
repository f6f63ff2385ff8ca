"""The bus over Zenoh: one robot's end of a peer-to-peer team, no router, no multicast.

Each robot opens a Zenoh session in peer mode that listens on its own endpoints and connects to its
peers' (``comm.zenoh.listen`` / ``connect``, e.g. ``tcp/127.0.0.1:7447``). Every message goes out on
key expression ``<team>/<robot>/<topic>`` inside the authenticated envelope of
:mod:`dslam.comm.envelope`, through :class:`~dslam.comm.reliable.ReliableEndpoint` (sequence numbers,
duplicates dropped, losses asked for again). Zenoh delivers on its own threads; received bytes wait in
a queue until :meth:`ZenohBus.step`, so the robot's code runs on one thread, as in one process.

For tests and measurements on loopback the sending side can drop messages and take links down, with
the in-process bus's :class:`~dslam.comm.inprocess.LinkParams` (drops and outages apply on the robot's
own clock; resent messages go through the same loss).
"""

from __future__ import annotations

import atexit
import json
import logging
import queue
import threading
import time
from collections import deque

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dslam.comm.bus import MAX_RECORDS, Bus, BusStats, Callback, Record, Status
from dslam.comm.envelope import MAX_ENVELOPE_BYTES, Envelope, TeamCipher
from dslam.comm.inprocess import LinkParams
from dslam.comm.reliable import CONTROL_TOPIC, ReliableEndpoint, ReliableParams

log = logging.getLogger(__name__)


class ZenohParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    team: str = Field("dslam", pattern=r"^[A-Za-z0-9_-]{1,32}$",
                      description="first chunk of every key expression")
    listen: list[str] = Field(default_factory=list, description="endpoints this robot listens on")
    connect: list[str] = Field(default_factory=list, description="peers' endpoints")
    reliable: ReliableParams = ReliableParams()
    link: LinkParams = LinkParams()  # simulated loss on the sending side, for tests and measurements
    links: dict[str, LinkParams] = Field(default_factory=dict,
                                         description="per sending robot, overrides `link`")
    seed: int = 0
    rx_budget_bytes: int = Field(64 << 20, ge=1 << 20, description="received bytes waiting to be handled; "
                                 "past it what arrives is dropped (rx_overflow)")


_OPEN: set = set()  # sessions not closed by their bus yet (Zenoh's sessions take no weak references)


def _session(p: ZenohParams):
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", json.dumps("peer"))
    c.insert_json5("listen/endpoints", json.dumps(p.listen))
    c.insert_json5("connect/endpoints", json.dumps(p.connect))
    c.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(c)
    _OPEN.add(session)
    return session


def _close_open_sessions() -> None:
    """A Zenoh session still open at exit keeps the interpreter from finishing (Python joins its callback
    threads, which end only with the session), so a program that failed before closing its bus would hang
    instead of exiting with its error. Runs before those threads are joined."""
    for session in list(_OPEN):
        try:
            session.close()
        except Exception as e:  # exiting anyway
            log.debug("closing a Zenoh session at exit: %s", e)


# threading's hook runs before non-daemon threads are joined (as concurrent.futures uses it); atexit after
getattr(threading, "_register_atexit", atexit.register)(_close_open_sessions)


class ZenohBus(Bus):
    def __init__(self, robot: str, params: ZenohParams, key: bytes, members: set[str] | None = None):
        self.robot, self.p = robot, params
        self._stats = BusStats()
        self._rx: queue.Queue[bytes] = queue.Queue()
        self._rx_bytes, self._rx_lock = 0, threading.Lock()  # bytes waiting in _rx (Zenoh's thread adds)
        self._subs: dict[str, list[Callback]] = {}
        self._rng = np.random.default_rng(params.seed)
        self.latency_s: deque[float] = deque(maxlen=MAX_RECORDS)  # the latest deliveries' latencies
        self.now = 0.0
        self.session = _session(params)
        self._publishers: dict[str, object] = {}
        cipher = TeamCipher(key, params.team)  # the team's name enters the key: teams never mix
        self.endpoint = ReliableEndpoint(robot, cipher, self._put, self._deliver, params.reliable,
                                         members=members)
        self._declared = {CONTROL_TOPIC}
        self._zsubs = [self.session.declare_subscriber(f"{params.team}/*/{CONTROL_TOPIC}", self._on_sample)]

    # -- transport -----------------------------------------------------------------------------------
    def _on_sample(self, sample) -> None:  # Zenoh's thread
        data = sample.payload.to_bytes()
        with self._rx_lock:  # a flood waits in a bounded queue, never an unbounded one
            if len(data) > MAX_ENVELOPE_BYTES or self._rx_bytes + len(data) > self.p.rx_budget_bytes:
                self.endpoint.counts["rx_overflow"] += 1
                return
            self._rx_bytes += len(data)
        self._rx.put(data)

    def _put(self, topic: str, data: bytes) -> None:
        link = self.p.links.get(self.robot, self.p.link)
        if link.down(self.now) or (link.drop_probability and self._rng.random() < link.drop_probability):
            self.endpoint.counts["dropped_by_link"] += 1
            return
        pub = self._publishers.get(topic)
        if pub is None:
            import zenoh

            # block rather than drop under congestion: a burst of resent submaps must not be thrown away
            pub = self._publishers[topic] = self.session.declare_publisher(
                f"{self.p.team}/{self.robot}/{topic}", congestion_control=zenoh.CongestionControl.BLOCK,
                reliability=zenoh.Reliability.RELIABLE)
        pub.put(data)
        self.endpoint.counts["wire_bytes"] += len(data)

    def _deliver(self, env: Envelope) -> None:
        self.latency_s.append(max(0.0, time.time() - env.stamp))
        self._stats.add(Record(env.seq, env.topic, env.sender, self.robot, len(env.payload), env.stamp,
                               time.time(), Status.DELIVERED))
        for cb in self._subs.get(env.topic, []):
            cb(env.sender, env.payload, self.now)

    # -- the Bus interface ---------------------------------------------------------------------------
    def subscribe(self, robot: str, topic: str, callback: Callback) -> None:
        if robot != self.robot:
            raise ValueError(f"this bus belongs to {self.robot}, not {robot}")
        self._subs.setdefault(topic, []).append(callback)
        if topic not in self._declared:
            self._declared.add(topic)
            self._zsubs.append(self.session.declare_subscriber(f"{self.p.team}/*/{topic}", self._on_sample))

    def publish(self, sender: str, topic: str, payload: bytes, t: float) -> None:
        if not isinstance(payload, (bytes, bytearray)):
            raise TypeError("the bus carries bytes only")
        self.now = max(self.now, t)
        seq = self.endpoint.send(topic, bytes(payload))
        self._stats.add(Record(seq, topic, sender, "*", len(payload), time.time(), None, Status.PENDING))

    def step(self, t: float) -> None:
        """Deliver what has arrived, and ask for / announce sequence numbers."""
        self.now = max(self.now, t)
        self.endpoint.tick()
        while True:
            try:
                data = self._rx.get_nowait()
            except queue.Empty:
                break
            with self._rx_lock:
                self._rx_bytes -= len(data)
            self.endpoint.on_raw(data)

    def linger(self, seconds: float, t: float, speed: float = 1.0) -> None:
        """Keep delivering and recovering for ``seconds`` of wall time after the robot's last frame at
        data time ``t``; the clock runs on (at ``speed``), so an outage can end meanwhile."""
        start = time.monotonic()
        while (elapsed := time.monotonic() - start) < seconds:
            self.step(t + elapsed * speed)
            time.sleep(0.02)

    @property
    def stats(self) -> BusStats:
        return self._stats

    def close(self) -> None:
        self.session.close()
        _OPEN.discard(self.session)
