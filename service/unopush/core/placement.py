"""Where a reference fits best inside a workspace (the goal's ``anchor: "auto"``). Pure, no I/O.

A reference anchored at the object may press against the workspace edge: the study's 0.15 m circle
anchored at a 0.2 m box leaves the box's far side a few cm from the +x edge, where the pusher cannot
get behind it. ``fit_shift`` finds the translation that keeps the reference furthest from the edge:

* the *margin* of a reference is the smallest distance of any waypoint to the workspace boundary
  (inside: positive). For a convex workspace given by the half-planes ``n_i . p >= c_i`` the margin
  of the reference moved by ``t`` is ``min_i (min_p n_i . p - c_i + n_i . t)``: a linear program in
  ``(t, margin)``;
* the target margin is the largest achievable one, capped at ``want_margin_m`` (beyond that more room
  does not help, and the reference should stay where it was asked for);
* among the shifts reaching the target, the shortest (L1) one: a reference that already fits stays put.

``restart_nearest`` lets a closed reference (a circle, a square) begin at the waypoint nearest the
object, so a shifted closed reference still starts where the object is.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from unopush.core.trajectories import Reference
from unopush.core.workspace import Workspace

# beyond this margin (m) more room does not help: the largest object (B, 0.2 m) is 0.1 m from its
# centre to its far side, plus the pusher (0.01 m) and its clearance
WANT_MARGIN_M = 0.12
# the optimum margin is relaxed by this much (m) in the second program so that rounding in the first
# one cannot make it infeasible
_MARGIN_SLACK_M = 1e-9


def _half_planes(workspace: Workspace) -> tuple[np.ndarray, np.ndarray]:
    """Unit inward normals (m, 2) and offsets (m,) of the counter-clockwise polygon: inside is n . p >= c."""
    A = np.asarray(workspace.vertices, dtype=float)
    E = np.roll(A, -1, axis=0) - A
    N = np.stack([-E[:, 1], E[:, 0]], axis=1) / np.hypot(E[:, 0], E[:, 1])[:, None]
    return N, (N * A).sum(axis=1)


def margin(points_xy: np.ndarray, workspace: Workspace) -> float:
    """The smallest distance (m) of the points to the workspace boundary, negative if one is outside."""
    N, c = _half_planes(workspace)
    return float(((np.asarray(points_xy, dtype=float)[:, :2] @ N.T) - c).min())


def fit_shift(points_xy: np.ndarray, workspace: Workspace, want_margin_m: float = WANT_MARGIN_M) -> np.ndarray:
    """The translation (2,) (m) that gives the points the largest margin to the workspace boundary up to
    ``want_margin_m``, the shortest such one (see the module doc). Zero if the program fails."""
    N, c = _half_planes(workspace)
    low = (np.asarray(points_xy, dtype=float)[:, :2] @ N.T).min(axis=0) - c  # margin of each edge at t = 0
    # 1) max s  s.t.  s - n_i . t <= low_i   (variables tx, ty, s)
    best = linprog([0.0, 0.0, -1.0], A_ub=np.column_stack([-N, np.ones(len(N))]), b_ub=low,
                   bounds=[(None, None)] * 3, method="highs")
    if best.status != 0:
        return np.zeros(2)
    target = min(float(best.x[2]), float(want_margin_m)) - _MARGIN_SLACK_M
    # 2) min |tx| + |ty|  s.t.  n_i . t >= target - low_i   (variables tx, ty, |tx|, |ty|)
    a_margin = np.column_stack([-N, np.zeros((len(N), 2))])
    a_abs = np.array([[1.0, 0.0, -1.0, 0.0], [-1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, -1.0], [0.0, -1.0, 0.0, -1.0]])
    short = linprog([0.0, 0.0, 1.0, 1.0], A_ub=np.vstack([a_margin, a_abs]),
                    b_ub=np.concatenate([low - target, np.zeros(4)]),
                    bounds=[(None, None), (None, None), (0, None), (0, None)], method="highs")
    return np.asarray(short.x[:2] if short.status == 0 else best.x[:2], dtype=float)


def is_closed(reference: Reference) -> bool:
    """Whether the reference ends where it starts (within one waypoint spacing)."""
    P = reference.points
    return len(P) > 2 and float(np.hypot(*(P[-1, :2] - P[0, :2]))) <= reference.spacing_m


def restart_nearest(reference: Reference, xy: np.ndarray) -> Reference:
    """A closed reference re-started at its waypoint nearest ``xy`` (same shape, same direction); an open
    one unchanged."""
    if not is_closed(reference):
        return reference
    P = reference.points
    loop = P[:-1] if np.hypot(*(P[-1, :2] - P[0, :2])) < 1e-9 else P  # the closing waypoint repeats the first
    k = int(np.argmin(np.hypot(*(loop[:, :2] - np.asarray(xy, dtype=float)[:2]).T)))
    rolled = np.concatenate([loop[k:], loop[:k + 1]])
    return Reference(rolled, reference.spacing_m)


def place_inside(reference: Reference, workspace: Workspace, object_xy: np.ndarray,
                 want_margin_m: float = WANT_MARGIN_M) -> Reference:
    """The reference moved by ``fit_shift`` and, when closed, re-started at the waypoint nearest the object."""
    t = fit_shift(reference.points, workspace, want_margin_m)
    moved = reference.points.copy()
    moved[:, :2] += t
    return restart_nearest(Reference(moved, reference.spacing_m), object_xy)
