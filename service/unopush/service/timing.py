"""Bounded per-goal timing series (tick compute time, pose age): a goal of any length keeps a fixed
amount of memory.

Each series keeps the newest value (feedback), the last ``RECENT`` values (the service status) and a
uniform reservoir sample of at most ``RESERVOIR`` values (Vitter's algorithm R) for the goal's
percentiles, released when the goal has ended (:meth:`TimingSeries.release`). Up to ``RESERVOIR``
values (about 7 minutes at 20 Hz, longer than any study goal) the reservoir holds every value in
order, so the percentiles are exact; beyond that they are estimates
from a uniform sample of the whole goal. The reservoir draws from its own fixed-seed generator,
never from the goal's.
"""

from __future__ import annotations

import random
from array import array
from collections.abc import Iterator, Sequence

import numpy as np

RECENT = 200          # values per goal the service status aggregates
RESERVOIR = 8192      # values per goal kept for the result's percentiles


def percentile(values: Sequence[float], q: float) -> float:
    return float(np.percentile(values, q)) if len(values) else 0.0


class FloatRing:
    """The newest ``capacity`` floats, in one array allocated up front: 8 bytes a value, and no growth
    while it fills (a deque of floats takes about 32 bytes a value, allocated as it fills, which a
    30-minute soak saw as the service's memory creeping up)."""

    def __init__(self, capacity: int):
        self._values = array("d", bytes(8 * max(int(capacity), 0)))
        self._next = 0    # where the next value goes
        self._count = 0

    def append(self, value: float) -> None:
        size = len(self._values)
        if size == 0:
            return
        self._values[self._next] = value
        self._next = (self._next + 1) % size
        self._count = min(self._count + 1, size)

    def __len__(self) -> int:
        return self._count

    def newest(self, n: int) -> list[float]:
        """The newest ``n`` values (fewer if fewer came), oldest first."""
        n = min(max(int(n), 0), self._count)
        size = len(self._values)
        return [self._values[(self._next - n + i) % size] for i in range(n)]

    def __iter__(self) -> Iterator[float]:
        return iter(self.newest(self._count))


def newest_values(series: Sequence[TimingSeries], limit: int = RECENT) -> list[float]:
    """The newest ``limit`` values of ``series`` (ordered oldest first, each series' ``recent`` in order):
    what the service status aggregates, whatever number of finished goals it keeps."""
    out: list[float] = []
    for one in reversed(series):
        out[:0] = one.recent.newest(limit - len(out))
        if len(out) >= limit:
            break
    return out


class TimingSeries:
    def __init__(self, reservoir: int = RESERVOIR, recent: int = RECENT, seed: int = 0):
        self._capacity = reservoir
        self._sample = array("d")
        self._random = random.Random(seed)
        self.count = 0
        self.last = 0.0
        self.max = 0.0
        self.recent = FloatRing(recent)

    def add(self, value: float) -> None:
        self.count += 1
        self.last = value
        self.max = max(self.max, value)
        self.recent.append(value)
        if len(self._sample) < self._capacity:
            self._sample.append(value)
            return
        slot = self._random.randrange(self.count)  # keep the new value with probability capacity / count
        if slot < self._capacity:
            self._sample[slot] = value

    def release(self) -> None:
        """Drop the reservoir once the goal's percentiles are in its result: a finished goal keeps only
        its newest and recent values (for the status) and its count and maximum (64 KB less a series)."""
        self._sample = array("d")
        self._random = None  # type: ignore[assignment]  # 2.5 KB of generator state; no value comes any more

    def percentile(self, q: float) -> float:
        """The q-th percentile of the goal's values (exact up to ``RESERVOIR`` values, then sampled)."""
        return percentile(self._sample, q)
