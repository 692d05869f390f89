"""Where pushes met the object: the body-frame pusher positions at each motion onset that held.

Unlike the contact hull (a convex outer bound that drops points inside it once it is full), these keep
the concave faces too: the executor's fast approach runs on to the first of them along a push line."""

from __future__ import annotations

import numpy as np


class OnsetPoints:
    """Body-frame points (m), one per 1 mm cell, the ``max_points`` latest."""

    def __init__(self, cell_m: float = 0.001, max_points: int = 2000):
        self.cell_m, self.max_points = float(cell_m), int(max_points)
        self.points = np.zeros((0, 2))
        self._cells: list[tuple[int, int]] = []  # the points' cells, oldest first
        self._cell_set: set[tuple[int, int]] = set()

    def __len__(self) -> int:
        return len(self.points)

    def add(self, p_body) -> None:
        q = np.asarray(p_body, dtype=float).reshape(2)
        cell = (int(np.floor(q[0] / self.cell_m)), int(np.floor(q[1] / self.cell_m)))
        if cell in self._cell_set:
            return
        self._cells.append(cell)
        self._cell_set.add(cell)
        self.points = np.vstack([self.points, q])
        if len(self.points) > self.max_points:
            self._cell_set.discard(self._cells.pop(0))
            self.points = self.points[1:]

    def first_along(self, start, direction, lateral_m: float) -> tuple[float, np.ndarray] | None:
        """The first point within ``lateral_m`` of the ray ``start + s * direction`` (unit direction)
        ahead of its start: (its s in m, the point), None if there is none."""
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
        return float(s[k]), self.points[k].copy()
