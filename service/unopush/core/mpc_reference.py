"""The reference as the MPC reads it: split into rows, heading unwrapped, padded and windowed.

``PreparedReference`` is made once per reference (the ``Tracker`` makes it when a goal starts);
``window_tables`` builds the padded tables of one (window width, lookahead, dtype) on first use and
keeps them on the instance, so every later MPC call on the reference reuses them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def arc_lengths(reference: np.ndarray) -> np.ndarray:
    """Cumulative arc length ``(M,)`` (m) along the xy of a ``(M, >=2)`` reference; 0 at its start."""
    seg = np.hypot(*np.diff(reference[:, :2], axis=0).T)
    return np.concatenate([[0.0], np.cumsum(seg)])


@dataclass(frozen=True)
class WindowTables:
    """The reference padded with ``width + lookahead`` copies of its last waypoint, as tables the
    rollouts index with their waypoint indices ``j`` (0 <= j < M) without clipping (a clipped index
    repeats the last waypoint; argmin keeps the first of equal values, so the results are the same).

    xy_target: ``(2, M)`` xy of ``Y_{j+lookahead}`` (a view into the padded rows);
    win_xy: ``(2, width, M)`` with ``win_xy[:, w, j]`` the xy of ``Y_{j+w}``;
    win_theta: ``(width, M)`` the same for the unwrapped heading, or None (no angle weight);
    theta_target: ``(M,)`` unwrapped heading of ``Y_{j+lookahead}``.
    """

    xy_target: np.ndarray
    win_xy: np.ndarray
    win_theta: np.ndarray | None
    theta_target: np.ndarray


class PreparedReference:
    """A ``(M, 3)`` reference (m, m, rad) split for the MPC.

    points: ``(M, 3)`` float64; x, y: ``(M,)`` contiguous; theta: ``(M,)`` unwrapped heading, so the
    rollouts take heading differences without wrapping (a rollout's heading starts on the branch
    nearest the reference and evolves continuously); arc_length: ``(M,)`` cumulative (m).
    """

    def __init__(self, reference):
        ref = np.asarray(reference, dtype=float)
        self.points = ref
        self.x = np.ascontiguousarray(ref[:, 0])
        self.y = np.ascontiguousarray(ref[:, 1])
        self.theta = np.unwrap(ref[:, 2])
        self.arc_length = arc_lengths(ref)
        self._tables: dict[tuple, WindowTables] = {}

    def __len__(self) -> int:
        return len(self.points)

    def window_tables(self, width: int, lookahead: int, angles: bool, dtype=np.float64) -> WindowTables:
        """The ``WindowTables`` of ``width`` waypoints per window and ``lookahead`` (built once per
        argument set; ``angles`` adds ``win_theta``; every table in ``dtype``)."""
        key = (width, lookahead, angles, np.dtype(dtype).char)
        tables = self._tables.get(key)
        if tables is None:
            tables = self._tables[key] = self._build_tables(width, lookahead, angles, dtype)
        return tables

    def _build_tables(self, width: int, lookahead: int, angles: bool, dtype) -> WindowTables:
        M, pad = len(self.x), width + lookahead
        P = np.empty((3, M + pad), dtype=dtype)
        for i, v in enumerate((self.x, self.y, self.theta)):
            P[i, :M] = v
            P[i, M:] = v[-1]
        win = np.empty((3, width, M), dtype=dtype)
        for w in range(width):
            win[:, w] = P[:, w:w + M]
        return WindowTables(P[:2, lookahead:lookahead + M], np.ascontiguousarray(win[:2]),
                            win[2] if angles else None, P[2, lookahead:lookahead + M])
