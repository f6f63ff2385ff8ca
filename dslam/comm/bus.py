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


MAX_RECORDS = 200_000  # records a networked bus keeps one by one (about 40 MB); later ones are only counted


def _topic_counts() -> dict:
    return defaultdict(lambda: {"messages": 0, "bytes": 0, "delivered": 0})


def _robot_counts() -> dict:
    return defaultdict(lambda: {"sent_bytes": 0, "received_bytes": 0, "sent": 0, "received": 0})


def _count(r: Record, topics: dict, robots: dict, statuses: dict) -> None:
    topics[r.topic]["messages"] += 1
    topics[r.topic]["bytes"] += r.bytes
    topics[r.topic]["delivered"] += r.status is Status.DELIVERED
    robots[r.sender]["sent"] += 1
    robots[r.sender]["sent_bytes"] += r.bytes
    if r.status is Status.DELIVERED:
        robots[r.receiver]["received"] += 1
        robots[r.receiver]["received_bytes"] += r.bytes
    statuses[r.status.value] += 1


@dataclass
class BusStats:
    """Counts of everything published: per sending robot and per topic.

    ``records`` holds every record a bus appends; a bus whose records are final when made (a networked
    one) adds them through :meth:`add`, which keeps the first ``max_records`` one by one and only counts
    the rest (``not_kept``), so that a peer flooding valid messages cannot grow the log without bound. The
    counts below cover both."""

    records: list[Record] = field(default_factory=list)
    max_records: int = MAX_RECORDS
    not_kept: int = 0
    _topics: dict = field(default_factory=_topic_counts, repr=False)
    _robots: dict = field(default_factory=_robot_counts, repr=False)
    _statuses: dict = field(default_factory=lambda: defaultdict(int), repr=False)

    def add(self, r: Record) -> None:
        """Append a final record, or past ``max_records`` count it only."""
        if len(self.records) < self.max_records:
            self.records.append(r)
            return
        self.not_kept += 1
        _count(r, self._topics, self._robots, self._statuses)

    def _counts(self) -> tuple[dict, dict, dict]:
        topics, robots, statuses = _topic_counts(), _robot_counts(), defaultdict(int)
        for r in self.records:
            _count(r, topics, robots, statuses)
        for mine, theirs in ((topics, self._topics), (robots, self._robots)):
            for k, d in theirs.items():
                for f, v in d.items():
                    mine[k][f] += v
        for k, v in self._statuses.items():
            statuses[k] += v
        return topics, robots, statuses

    def by_topic(self) -> dict[str, dict[str, float]]:
        return dict(self._counts()[0])

    def by_robot(self) -> dict[str, dict[str, int]]:
        return dict(self._counts()[1])

    def by_status(self) -> dict[str, int]:
        return dict(self._counts()[2])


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
