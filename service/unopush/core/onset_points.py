"""Where pushes met the object: the body-frame pusher positions at each motion onset that held.

Unlike the contact hull (a convex outer bound that drops points inside it once it is full), these keep
the concave faces too: the executor's fast approach runs on to the first of them along a push line."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class OnsetHit(NamedTuple):
    """The first onset point along a ray: its distance ``s`` (m) along it, the point, the body-frame
    push direction it was met with and how far (m) that push's pusher came along it without moving the
    object (NaN when not known)."""

    s: float
    point: np.ndarray
    direction: np.ndarray
    free_m: float


class OnsetPoints:
    """Body-frame points (m), one per 1 mm cell, the ``max_points`` latest, each with the unit push
    direction it was met with and the free approach before it (the latest push in its cell)."""

    def __init__(self, cell_m: float = 0.001, max_points: int = 2000):
        self.cell_m, self.max_points = float(cell_m), int(max_points)
        self.points = np.zeros((0, 2))
        self.approaches = np.zeros((0, 3))  # per point: push direction (2), free approach (m)
        self._cells: list[tuple[int, int]] = []  # the points' cells, oldest first
        self._cell_set: set[tuple[int, int]] = set()

    def __len__(self) -> int:
        return len(self.points)

    def add(self, p_body, direction=None, free_m: float = math.nan) -> None:
        q = np.asarray(p_body, dtype=float).reshape(2)
        d = np.full(2, np.nan) if direction is None else np.asarray(direction, dtype=float).reshape(2)
        a = np.array([d[0], d[1], free_m])
        cell = (int(np.floor(q[0] / self.cell_m)), int(np.floor(q[1] / self.cell_m)))
        if cell in self._cell_set:
            self.approaches[self._cells.index(cell)] = a  # the point stays, its approach is the latest
            return
        self._cells.append(cell)
        self._cell_set.add(cell)
        self.points = np.vstack([self.points, q])
        self.approaches = np.vstack([self.approaches, a])
        if len(self.points) > self.max_points:
            self._cell_set.discard(self._cells.pop(0))
            self.points = self.points[1:]
            self.approaches = self.approaches[1:]

    def first_along(self, start, direction, lateral_m: float) -> OnsetHit | None:
        """The first point within ``lateral_m`` of the ray ``start + s * direction`` (unit direction)
        ahead of its start, None if there is none."""
        if not len(self.points):
            return None
        d = np.asarray(direction, dtype=float)
        rel = self.points - np.asarray(start, dtype=float)
        s = rel @ d
        lateral = np.abs(rel @ np.array([-d[1], d[0]]))
        near = np.flatnonzero((s >= 0.0) & (lateral <= lateral_m))
        if not len(near):
            return None
        k = near[np.argmin(s[near])]
        return OnsetHit(float(s[k]), self.points[k].copy(), self.approaches[k, :2].copy(), float(self.approaches[k, 2]))
