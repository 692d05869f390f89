"""Pressure distributions over a footprint: support points at a density per area and their weights.

The support points are the cell centres of a lattice of at most ``spacing`` (default DEFAULT_SPACING_M)
that lie in the footprint, so each point stands for the same area. ``centred_weights`` puts the centre
of pressure on the centre of mass: the pressure of a rigid footprint on an elastic table, linear in
position where it presses and zero where the footprint lifts off, w_i ∝ max(0, 1 + g·(r_i − c)). It is
the usual linear pressure whenever that is non-negative everywhere, and it exists for every centre of
mass strictly inside the convex hull of the support points.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from unopush_sim.footprint import Region, lattice

DEFAULT_SPACING_M = 0.005   # lattice spacing of the support points (one per 25 mm² of footprint)
MAX_SUPPORT_POINTS = 2000   # the default spacing grows for footprints that would need more
NEWTON_ITERS = 100
CENTRE_TOL_M = 1e-9


class PressureError(ValueError):
    """The requested pressure cannot be built (spec.py turns it into a SpecError naming the field)."""


def support_points(regions: list[Region], spacing_m: float | None = None) -> np.ndarray:
    """The K x 2 support points of the union of ``regions``; the default spacing is DEFAULT_SPACING_M,
    made coarser when the footprint would need more than MAX_SUPPORT_POINTS."""
    spacing = DEFAULT_SPACING_M if spacing_m is None else spacing_m
    pts = lattice(regions, spacing)
    while spacing_m is None and len(pts) > MAX_SUPPORT_POINTS:
        spacing *= 1.05 * math.sqrt(len(pts) / MAX_SUPPORT_POINTS)
        pts = lattice(regions, spacing)
    if len(pts) > MAX_SUPPORT_POINTS:
        raise PressureError(f"gives {len(pts)} support points, at most {MAX_SUPPORT_POINTS}: use a coarser spacing")
    return pts


def inside_hull(xy: np.ndarray, c: np.ndarray, margin_m: float = 1e-9) -> bool:
    """Whether ``c`` lies inside the convex hull of the points, at least ``margin_m`` from its edge."""
    try:
        hull = ConvexHull(xy)
    except QhullError:  # the points span no area: no centre off their line can be reached
        return False
    return bool((hull.equations[:, :2] @ c + hull.equations[:, 2] <= -margin_m).all())


def centred_weights(xy: np.ndarray, com_xy: np.ndarray) -> np.ndarray:
    """Weights (>= 0, sum 1) of the support points whose centre is ``com_xy``: the lift-off linear
    pressure, found as the minimiser of the convex F(g) = ½ Σ max(0, 1 + g·d_i)² (d_i = r_i − c,
    scaled), whose gradient Σ max(0, 1 + g·d_i) d_i vanishes exactly when the centre is c. Newton's
    method on the active points with a backtracking line search; raises PressureError when ``com_xy``
    is not strictly inside the points' convex hull."""
    c = np.asarray(com_xy, dtype=float)
    if not inside_hull(xy, c):
        raise PressureError("outside the convex hull of the support points")
    d = xy - c
    d = d / math.sqrt(float((d ** 2).sum(axis=1).mean()))  # unit RMS: the tolerances below are relative

    def objective(g: np.ndarray) -> float:
        t = np.maximum(0.0, 1.0 + d @ g)
        return 0.5 * float(t @ t)

    g = np.zeros(2)
    for _ in range(NEWTON_ITERS):
        t = 1.0 + d @ g
        active = t > 0
        grad = d[active].T @ t[active]
        if np.linalg.norm(grad) <= 1e-13 * t[active].sum():
            break
        step = np.linalg.solve(d[active].T @ d[active] + 1e-12 * np.eye(2), grad)
        f0, s = objective(g), 1.0
        while objective(g - s * step) > f0 - 1e-4 * s * float(grad @ step) and s > 1e-12:
            s /= 2
        g = g - s * step
    w = np.maximum(0.0, 1.0 + d @ g)
    w = w / w.sum()
    if np.linalg.norm(w @ xy - c) > CENTRE_TOL_M:
        raise PressureError("no non-negative pressure puts its centre there")
    return w
