"""A deterministic in-process bus driven by the dataset clock, with simulated links.

Each directed link (sender -> receiver) has a bandwidth (bit/s; messages queue behind each other), a
latency (s), a random drop probability and outage windows ``[t0, t1)``. What is sent during an outage is
lost (``outage_mode: drop``), or held by the sender and delivered when the link is back
(``outage_mode: queue``, a store-and-forward link: the late submaps of the paper's re-established links).
Random drops come from one generator seeded from the config, so a run is reproducible.
"""

from __future__ import annotations

import heapq
import logging
from enum import Enum

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from dslam.comm.bus import Bus, BusStats, Callback, Record, Status

log = logging.getLogger(__name__)


class OutageMode(str, Enum):
    DROP = "drop"
    QUEUE = "queue"


class LinkParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    outage_mode: OutageMode = OutageMode.DROP
    bandwidth_bps: float | None = Field(None, gt=0, description="None: unlimited")
    latency_s: float = Field(0.0, ge=0)
    drop_probability: float = Field(0.0, ge=0, le=1)
    outages: list[tuple[float, float]] = Field(default_factory=list, description="[t0, t1) windows, s")

    @field_validator("outages")
    @classmethod
    def _ordered(cls, v):
        for t0, t1 in v:
            if t1 <= t0:
                raise ValueError(f"outage window [{t0}, {t1}) is empty")
        return v

    def down(self, t: float) -> bool:
        return any(t0 <= t < t1 for t0, t1 in self.outages)

    def back_up(self, t: float) -> float:
        """When the link is up again after time t (t itself if it is up)."""
        while self.down(t):
            t = max(t1 for t0, t1 in self.outages if t0 <= t < t1)
        return t


class BusConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    seed: int = 0
    default: LinkParams = LinkParams()
    links: dict[str, LinkParams] = Field(default_factory=dict, description="per link, keyed 'r0->r1'")


class InProcessBus(Bus):
    def __init__(self, cfg: BusConfig = BusConfig()):
        self.cfg = cfg
        self._rng = np.random.default_rng(cfg.seed)
        self._subs: dict[str, list[tuple[str, Callback]]] = {}
        self._queue: list[tuple[float, int, Callback, str, bytes, Record]] = []
        self._busy_until: dict[tuple[str, str], float] = {}
        self._stats = BusStats()
        self._seq = 0
        self.now = 0.0

    @property
    def stats(self) -> BusStats:
        return self._stats

    def link(self, sender: str, receiver: str) -> LinkParams:
        return self.cfg.links.get(f"{sender}->{receiver}", self.cfg.default)

    def subscribe(self, robot: str, topic: str, callback: Callback) -> None:
        self._subs.setdefault(topic, []).append((robot, callback))
        self._subs[topic].sort(key=lambda rc: rc[0])

    def publish(self, sender: str, topic: str, payload: bytes, t: float) -> None:
        if not isinstance(payload, (bytes, bytearray)):
            raise TypeError("the bus carries bytes only")
        payload = bytes(payload)
        for receiver, cb in self._subs.get(topic, []):
            if receiver == sender:
                continue
            rec = Record(self._seq, topic, sender, receiver, len(payload), t)
            self._seq += 1
            self._stats.records.append(rec)
            link = self.link(sender, receiver)
            if link.down(t) and link.outage_mode is OutageMode.DROP:
                rec.status = Status.OUTAGE
                continue
            if link.drop_probability and self._rng.random() < link.drop_probability:
                rec.status = Status.LOST
                continue
            start = max(link.back_up(t), self._busy_until.get((sender, receiver), t))
            tx = 0.0 if link.bandwidth_bps is None else len(payload) * 8.0 / link.bandwidth_bps
            self._busy_until[(sender, receiver)] = start + tx
            heapq.heappush(self._queue, (start + tx + link.latency_s, rec.seq, cb, sender, payload, rec))

    def step(self, t: float) -> None:
        self.now = max(self.now, t)
        while self._queue and self._queue[0][0] <= t:
            due, _, cb, sender, payload, rec = heapq.heappop(self._queue)
            rec.status, rec.t_delivered = Status.DELIVERED, due
            cb(sender, payload, due)

    def flush(self) -> None:
        """Deliver everything still in flight (end of a run)."""
        if self._queue:
            self.step(max(q[0] for q in self._queue))
