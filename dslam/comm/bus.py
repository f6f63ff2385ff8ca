"""The message bus interface robots talk through, and the record of what crossed it.

Robots only ever hand bytes to a bus and get bytes back: no Python object crosses from one robot to
another, so the same robot code runs in one process (``InProcessBus``) or on separate machines (a
networked bus behind the same interface).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum

Callback = Callable[[str, bytes, float], None]  # (sender, payload, delivery time in s)
LOGGED_PER_REASON = 20  # drops of one reason logged one by one; the rest only counted


def count_drop(counts, reason: str, logger, owner: str, what: str) -> None:
    """Count a dropped message under ``reason`` in ``counts`` (a Counter) and log the first
    ``LOGGED_PER_REASON`` of each reason: a flood is counted, not written to the log line by line."""
    counts[reason] += 1
    if counts[reason] <= LOGGED_PER_REASON:
        last = counts[reason] == LOGGED_PER_REASON
        logger.warning("%s: dropped %s%s", owner, what, " (further ones counted only)" if last else "")


class Status(str, Enum):
    PENDING = "pending"
    DELIVERED = "delivered"
    LOST = "lost"  # random loss on the link
    OUTAGE = "outage"  # link down when sent


@dataclass
class Record:
    seq: int
    topic: str
    sender: str
    receiver: str
    bytes: int
    t_sent: float
    t_delivered: float | None = None
    status: Status = Status.PENDING


@dataclass
class BusStats:
    """Counts of everything published: per sending robot and per topic."""

    records: list[Record] = field(default_factory=list)

    def by_topic(self) -> dict[str, dict[str, float]]:
        out: dict[str, dict[str, float]] = defaultdict(lambda: {"messages": 0, "bytes": 0, "delivered": 0})
        for r in self.records:
            d = out[r.topic]
            d["messages"] += 1
            d["bytes"] += r.bytes
            d["delivered"] += r.status is Status.DELIVERED
        return dict(out)

    def by_robot(self) -> dict[str, dict[str, int]]:
        out: dict[str, dict[str, int]] = defaultdict(lambda: {"sent_bytes": 0, "received_bytes": 0,
                                                              "sent": 0, "received": 0})
        for r in self.records:
            out[r.sender]["sent"] += 1
            out[r.sender]["sent_bytes"] += r.bytes
            if r.status is Status.DELIVERED:
                out[r.receiver]["received"] += 1
                out[r.receiver]["received_bytes"] += r.bytes
        return dict(out)

    def by_status(self) -> dict[str, int]:
        out: dict[str, int] = defaultdict(int)
        for r in self.records:
            out[r.status.value] += 1
        return dict(out)


class Bus(ABC):
    """Publish/subscribe of byte payloads between named robots."""

    @abstractmethod
    def subscribe(self, robot: str, topic: str, callback: Callback) -> None:
        """Deliver every payload that *another* robot publishes on ``topic`` to ``callback``."""

    @abstractmethod
    def publish(self, sender: str, topic: str, payload: bytes, t: float) -> None:
        """Send ``payload`` from ``sender`` at time ``t`` (s) to every subscriber of ``topic``."""

    def step(self, t: float) -> None:  # noqa: B027 (a no-op by default, not abstract: overriding is optional)
        """Advance the bus clock to ``t``, delivering what is due (networked buses deliver on their own)."""

    @property
    @abstractmethod
    def stats(self) -> BusStats: ...
