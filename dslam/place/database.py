"""A database of place descriptors queried in one vectorised call per query.

Entries are stacked in one contiguous array (grown by doubling) so that a query against thousands of
descriptors is a single batched correlation; each recognizer says what it stacks (``stack_vector``) and
along which axis (``stack_axis``). Keys are caller-chosen (e.g. keyframe ids).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dslam.place.ring import Ring, RingParams
from dslam.place.scancontext import ScanContext, ScanContextParams


@dataclass(frozen=True)
class Match:
    key: int
    score: float
    yaw: float  # radians; RING: modulo pi, resolved by relative_pose


class DescriptorDB:
    def __init__(self, recognizer):
        self.recognizer = recognizer
        self.keys: list[int] = []
        self.descriptors: list = []
        self._stack: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.keys)

    def add(self, key: int, desc) -> None:
        v = self.recognizer.stack_vector(desc)
        axis = self.recognizer.stack_axis
        n = len(self.keys)
        if self._stack is None:
            shape = list(v.shape)
            shape.insert(axis, 16)
            self._stack = np.empty(shape, v.dtype)
        elif n == self._stack.shape[axis]:
            self._stack = np.concatenate([self._stack, np.empty_like(self._stack)], axis=axis)
        np.moveaxis(self._stack, axis, 0)[n] = v
        self.keys.append(key)
        self.descriptors.append(desc)

    def scores(self, desc) -> tuple[np.ndarray, np.ndarray]:
        if not self.keys:
            return np.zeros(0), np.zeros(0)
        axis = self.recognizer.stack_axis
        view = np.moveaxis(np.moveaxis(self._stack, axis, 0)[: len(self.keys)], 0, axis)
        return self.recognizer.correlate(desc, view)

    def query(self, desc, k: int = 1, exclude_recent: int = 0,
              allowed: np.ndarray | None = None) -> list[Match]:
        """Best ``k`` matches, skipping the ``exclude_recent`` newest entries (for intra-robot queries) and,
        given ``allowed`` (a bool per entry, in the order added), the entries it does not hold."""
        scores, yaws = self.scores(desc)
        n = len(scores) - exclude_recent
        if n <= 0:
            return []
        if allowed is None:
            order = np.argsort(-scores[:n])[:k]
        else:
            index = np.flatnonzero(allowed[:n])
            order = index[np.argsort(-scores[index])[:k]]
        return [Match(self.keys[i], float(scores[i]), float(yaws[i])) for i in order]

    def descriptor(self, key: int):
        return self.descriptors[self.keys.index(key)]


def make_recognizer(name: str, ring: RingParams = RingParams(),
                    scan_context: ScanContextParams = ScanContextParams()):
    if name == "ring":
        return Ring(ring)
    if name == "scan_context":
        return ScanContext(scan_context)
    raise ValueError(f"unknown place descriptor {name!r}: ring or scan_context")
