"""Where a reference fits best inside a workspace (the goal's ``anchor: "auto"``). Pure, no I/O.

A reference anchored at the object may press against the workspace edge: the study's 0.15 m circle
anchored at a 0.2 m box leaves the box's far side a few cm from the edge, where the pusher cannot get
behind it. ``place_inside`` keeps the reference's start at the object and turns it about the object:

* the *margin* of a reference is the smallest distance of any waypoint to the workspace boundary
  (inside: positive);
* the object-anchored reference is turned about the object's position in steps of ``TURN_STEP_DEG``
  (its start stays at the object, its first heading changes); the turn nearest the object's own
  heading whose margin reaches ``want_margin_m`` is taken (beyond that more room does not help), else
  the turn with the largest margin;
* only if no turn fits the reference inside the workspace at all (margin < 0) it is also moved by
  ``fit_shift``: the translation with the largest margin up to ``want_margin_m``, the shortest such one
  (a linear program: for the half-planes ``n_i . p >= c_i`` of the convex workspace the margin of the
  reference moved by ``t`` is ``min_i (min_p n_i . p - c_i + n_i . t)``); a closed reference (a circle,
  a square) is then re-started at its waypoint nearest the object (``restart_nearest``), an open one
  begins where the shift put it.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from unopush.core.se2 import wrap_angle
from unopush.core.trajectories import Reference
from unopush.core.workspace import Workspace

# beyond this margin (m) more room does not help: the largest object (B, 0.2 m) is 0.1 m from its
# centre to its far side, plus the pusher (0.01 m) and its clearance
WANT_MARGIN_M = 0.12
# the turns tried about the object (deg): a 0.15 m circle's centre moves 2.6 mm per degree
TURN_STEP_DEG = 1.0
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


def turned_about(reference: Reference, xy: np.ndarray, angle_rad: float) -> Reference:
    """The reference rotated by ``angle_rad`` about the point ``xy`` (headings turned with it)."""
    c, s_ = np.cos(angle_rad), np.sin(angle_rad)
    P = reference.points.copy()
    rel = P[:, :2] - np.asarray(xy, dtype=float)[:2]
    P[:, 0] = xy[0] + c * rel[:, 0] - s_ * rel[:, 1]
    P[:, 1] = xy[1] + s_ * rel[:, 0] + c * rel[:, 1]
    P[:, 2] = wrap_angle(P[:, 2] + angle_rad)
    return Reference(P, reference.spacing_m)


def best_turn(reference: Reference, workspace: Workspace, xy: np.ndarray,
              want_margin_m: float = WANT_MARGIN_M) -> tuple[Reference, float]:
    """The reference turned about ``xy`` as in the module doc, and its margin (m)."""
    steps = int(round(180.0 / TURN_STEP_DEG))
    turns = sorted((np.radians(k * TURN_STEP_DEG) for k in range(-steps + 1, steps + 1)), key=abs)
    best, best_margin = reference, -np.inf
    for angle in turns:  # nearest the object's own heading first
        turned = turned_about(reference, xy, angle)
        m = margin(turned.points, workspace)
        if m >= want_margin_m:
            return turned, m
        if m > best_margin:
            best, best_margin = turned, m
    return best, best_margin


def place_inside(reference: Reference, workspace: Workspace, object_xy: np.ndarray,
                 want_margin_m: float = WANT_MARGIN_M) -> Reference:
    """The object-anchored ``reference`` placed as in the module doc."""
    turned, m = best_turn(reference, workspace, object_xy, want_margin_m)
    if m >= 0.0:
        return turned
    t = fit_shift(turned.points, workspace, want_margin_m)
    moved = turned.points.copy()
    moved[:, :2] += t
    return restart_nearest(Reference(moved, reference.spacing_m), object_xy)
