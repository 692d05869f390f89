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
from collections import deque
from collections.abc import Sequence

import numpy as np

RECENT = 200          # values per goal the service status aggregates
RESERVOIR = 8192      # values per goal kept for the result's percentiles


def percentile(values: Sequence[float], q: float) -> float:
    return float(np.percentile(values, q)) if len(values) else 0.0


def newest_values(series: Sequence[TimingSeries], limit: int = RECENT) -> list[float]:
    """The newest ``limit`` values of ``series`` (ordered oldest first, each series' ``recent`` in order):
    what the service status aggregates, whatever number of finished goals it keeps."""
    out: list[float] = []
    for one in reversed(series):
        out[:0] = list(one.recent)[-(limit - len(out)):]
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
        self.recent: deque[float] = deque(maxlen=recent)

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

    def percentile(self, q: float) -> float:
        """The q-th percentile of the goal's values (exact up to ``RESERVOIR`` values, then sampled)."""
        return percentile(self._sample, q)
