"""Where the object is, learned from contact: the body-frame pusher positions seen while pushing.

While the pusher pushes, its centre lies on the object's outline grown by the pusher radius (the
Minkowski sum); in the object's body frame these points stay put however the object moves. Their
convex hull H therefore lies inside the grown object (for a convex object; for a concave one H
also covers its notches, which only makes routes around H longer and approaches start earlier).
The executor uses H to start pushes just outside the object and to move between pushes on a short
route around it instead of the full clearance circle (docs/algorithm.md, "Execution").

H misses the parts of the object nobody touched yet. Two safeguards: the ``outline`` used for
routes and entries extends H across its gaps (each long edge replaced by the corner where its
neighbouring edges' extensions meet, or by their runs out to the cap radius when they do not meet:
a box's corner between two pushed faces, or its unpushed end, up to the clearance circle); and
every use asks ``covered``: each angular sector of ``bin_rad`` (about the body origin) that a route
sweeps, or that holds a push line's entry point, must hold a contact point (else the executor goes
round the clearance circle there), and the body origin's ray at each such angle must leave the
outline (an object pushed from one side only has a hull that does not surround the origin). A push
line's entry counts only within ``gap_m`` of a contact point: on a touched part of the surface.

Pure geometry on (n, 2) arrays in metres, body frame; no I/O.
"""

from __future__ import annotations

import math

import numpy as np

from unopush.core.se2 import wrap_angle


def _signed_edge_distance(V: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Largest signed distance ``(n,)`` of each point to the edge lines of the convex polygon V
    (counter-clockwise): > 0 outside (a lower bound of the distance), <= 0 inside (minus the depth)."""
    E = np.roll(V, -1, axis=0) - V
    n = np.stack([E[:, 1], -E[:, 0]], axis=1) / np.maximum(np.hypot(E[:, 0], E[:, 1]), 1e-15)[:, None]
    P = np.asarray(points, float).reshape(-1, 2)
    return ((P[:, None, :] - V[None]) * n[None]).sum(axis=2).max(axis=1)


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Vertices ``(k, 2)`` of the convex hull of ``points (n, 2)``, counter-clockwise (Andrew's
    monotone chain); fewer than three distinct points are returned as they are (sorted)."""
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)
    if len(pts) < 3:
        return pts

    def half(seq) -> list:
        out: list = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0.0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def ray_exit(vertices: np.ndarray, phis: np.ndarray) -> np.ndarray:
    """Distance ``(m,)`` from the origin to where the rays at angles ``phis (m,)`` leave the convex
    polygon ``vertices (k, 2)`` (counter-clockwise, origin inside or on its boundary; 0 for rays that
    leave it at once)."""
    V = vertices
    E = np.roll(V, -1, axis=0) - V                           # (k, 2) edges
    u = np.stack([np.cos(phis), np.sin(phis)], axis=1)       # (m, 2)
    # ray t u meets edge V_i + s E_i: t = cross(V_i, E_i) / cross(u, E_i), 0 <= s <= 1
    num = V[:, 0] * E[:, 1] - V[:, 1] * E[:, 0]              # (k,)
    den = u[:, :1] * E[None, :, 1] - u[:, 1:] * E[None, :, 0]  # (m, k)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num[None, :] / den
        s = (u[:, :1] * V[None, :, 1] - u[:, 1:] * V[None, :, 0]) / (-den)
    ok = (den > 1e-15) & (s >= -1e-9) & (s <= 1 + 1e-9) & (t > 0)
    return np.where(ok, t, 0.0).max(axis=1)


def line_entry(vertices: np.ndarray, start: np.ndarray, direction: np.ndarray) -> float | None:
    """Smallest s >= 0 at which ``start + s direction`` (unit direction) is inside the convex
    polygon, or None if the line misses it (Cyrus-Beck clipping)."""
    V = vertices
    if len(V) < 3:
        return None
    E = np.roll(V, -1, axis=0) - V
    normals = np.stack([E[:, 1], -E[:, 0]], axis=1)  # outward for counter-clockwise vertices
    lo, hi = 0.0, math.inf
    for n, v in zip(normals, V, strict=True):
        denom = float(n @ direction)
        dist = float(n @ (start - v))  # > 0: start outside this edge
        if abs(denom) < 1e-15:
            if dist > 0:
                return None
            continue
        s = -dist / denom
        if denom < 0:
            lo = max(lo, s)
        else:
            hi = min(hi, s)
        if lo > hi:
            return None
    return lo


def line_entries(vertices: np.ndarray, starts: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``line_entry`` of many lines at once: ``starts, directions (n, 2)`` -> (s (n,), hit (n,) bool);
    s is 0 where the line misses."""
    V = vertices
    E = np.roll(V, -1, axis=0) - V
    normals = np.stack([E[:, 1], -E[:, 0]], axis=1)
    denom = directions @ normals.T                                   # (n, k)
    dist = ((starts[:, None, :] - V[None]) * normals[None]).sum(2)   # (n, k), > 0 outside the edge
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -dist / denom
    parallel = np.abs(denom) < 1e-15
    lo = np.where(denom < 0, s, -np.inf).max(axis=1).clip(min=0.0)
    hi = np.where(denom > 0, s, np.inf).min(axis=1)
    hit = (lo <= hi) & ~(parallel & (dist > 0)).any(axis=1)
    return np.where(hit, lo, 0.0), hit


def swept_contact(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The point of the segment from ``a`` to ``b`` (body frame) nearest the body origin: where a pusher
    that swept from a to b in one tick most likely met the object. At travel speed a tick is 5 mm, and
    the pusher's position at the tick's end lies past the contact: taken as the contact, a hop that
    clipped a box's corner put a point 6 mm outside it, and the outline built on it covered the whole
    face beside (every later push on that face then started from the clearance circle)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    g = b - a
    gg = float(g @ g)
    t = 0.0 if gg <= 0.0 else min(max(-float(a @ g) / gg, 0.0), 1.0)
    return a + t * g


class ContactHull:
    """Contact points (body frame, m), their convex hull and its outline; see the module docstring.

    bin_rad: width of the angular sectors of ``covered``; min_points: fewer points never cover;
    gap_m: hull edges longer than this are gaps the outline extends across; cap_m: the outline's
    largest radius (the executor's clearance circle); cell_m: points closer than about this to a
    kept one are dropped; max_points: beyond this many, points more than ``cell_m`` inside the hull
    are dropped (those on it, faces included, stay)."""

    def __init__(self, bin_rad: float = 0.2, min_points: int = 8, gap_m: float = 0.01, cap_m: float = 0.12,
                 cell_m: float = 0.001, max_points: int = 400):
        self.bin_rad = float(bin_rad)
        self.n_bins = max(int(round(2 * math.pi / self.bin_rad)), 1)
        self.min_points, self.max_points = int(min_points), int(max_points)
        self.gap_m, self.cell_m = float(gap_m), float(cell_m)
        self._cells: set[tuple[int, int]] = set()
        self._cap = float(cap_m)
        self.points = np.zeros((0, 2))
        self.seen = np.zeros(self.n_bins, bool)
        self._invalidate()

    def _invalidate(self) -> None:
        self._hull: np.ndarray | None = None
        self._outline: np.ndarray | None = None
        self._grown: dict[float, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.points)

    def clear(self) -> None:
        self.points = np.zeros((0, 2))
        self.seen[:] = False
        self._cells.clear()
        self._invalidate()

    @property
    def cap_m(self) -> float:
        return self._cap

    @cap_m.setter
    def cap_m(self, value: float) -> None:
        if value != self._cap:
            self._cap = float(value)
            self._outline, self._grown = None, {}

    def add(self, p_body) -> None:
        """Add contact point(s) ``(2,)`` or ``(n, 2)``."""
        new = []
        for q in np.asarray(p_body, dtype=float).reshape(-1, 2):
            cell = (int(math.floor(q[0] / self.cell_m)), int(math.floor(q[1] / self.cell_m)))
            if cell not in self._cells:
                self._cells.add(cell)
                new.append(q)
        if not new:
            return
        p = np.array(new)
        self.points = np.vstack([self.points, p])
        self.seen[self._bin(np.arctan2(p[:, 1], p[:, 0]))] = True
        self._invalidate()
        if len(self.points) > self.max_points:
            self.points = self.points[self.depth(self.points) < self.cell_m]
            self._invalidate()

    def _bin(self, phi) -> np.ndarray:
        return (np.floor((np.asarray(phi) % (2 * math.pi)) / (2 * math.pi) * self.n_bins).astype(int)) % self.n_bins

    @property
    def vertices(self) -> np.ndarray:
        """Vertices ``(k, 2)`` of the hull of the points, counter-clockwise."""
        if self._hull is None:
            self._hull = convex_hull(self.points)
        return self._hull

    @property
    def outline(self) -> np.ndarray:
        """The hull extended across its gaps (module docstring), counter-clockwise vertices."""
        if self._outline is None:
            self._outline = self._extend(self.vertices)
        return self._outline

    def _extend(self, V: np.ndarray) -> np.ndarray:
        k = len(V)
        if k < 4:
            return V
        extra = []
        for i in range(k):
            a, b = V[i], V[(i + 1) % k]
            if not self._is_gap(a, b):
                continue  # a touched face
            ea, eb = a - V[i - 1], b - V[(i + 2) % k]  # the neighbours' directions, run on past a and b
            g = b - a
            if min(abs(_cross(ea, g)) / np.hypot(*ea), abs(_cross(eb, g)) / np.hypot(*eb)) < 1e-3 * np.hypot(*g):
                continue  # a neighbour runs along the gap (one straight face): nothing sticks out
            M = np.array([[ea[0], -eb[0]], [ea[1], -eb[1]]])
            if abs(np.linalg.det(M)) > 1e-12:
                t, s = np.linalg.solve(M, b - a)
                corner = a + t * ea
                if t >= 0 and s >= 0 and np.hypot(*corner) <= self._cap:
                    extra.append(corner)
                    continue
            extra += [self._run_to_cap(a, ea), self._run_to_cap(b, eb)]
        return convex_hull(np.vstack([V] + extra)) if extra else V

    def _is_gap(self, a: np.ndarray, b: np.ndarray, near_m: float = 0.001) -> bool:
        """No contact points along the edge a-b (within ``near_m`` of it) at spacings up to ``gap_m``:
        a straight face the pusher slid along is no gap, though the hull keeps only its ends."""
        g = b - a
        length = float(np.hypot(*g))
        if length <= self.gap_m:
            return False
        u = g / length
        rel = self.points - a
        t = rel @ u
        on = (np.abs(rel @ np.array([-u[1], u[0]])) < near_m) & (t > 0) & (t < length)
        stops = np.concatenate([[0.0], np.sort(t[on]), [length]])
        return bool(np.diff(stops).max() > self.gap_m)

    def _run_to_cap(self, p: np.ndarray, e: np.ndarray) -> np.ndarray:
        """Where the ray from p along e reaches the cap circle (p itself when p is beyond it)."""
        u = e / max(np.hypot(*e), 1e-15)
        b, q = float(p @ u), float(p @ p) - self._cap ** 2
        return p if q >= 0 else p + u * (-b + math.sqrt(b * b - q))

    def grown(self, margin_m: float) -> np.ndarray:
        """Vertices of the outline grown by ``margin_m`` (the hull of its vertices moved by the margin in
        16 directions: within cos(pi/16) = 98 % of the exact Minkowski sum)."""
        out = self._grown.get(margin_m)
        if out is None:
            a = np.arange(16) * (2 * math.pi / 16)
            ring = margin_m * np.stack([np.cos(a), np.sin(a)], axis=1)
            out = self._grown[margin_m] = convex_hull((self.outline[:, None, :] + ring[None]).reshape(-1, 2))
        return out

    def usable(self) -> bool:
        """Enough points for a hull (``min_points``, spanning an area)."""
        return len(self.points) >= self.min_points and len(self.vertices) >= 3

    def covered_at(self, phis: np.ndarray) -> np.ndarray:
        """``(m,)`` True where the sector of each angle holds a contact point and the body origin's ray
        at that angle leaves the outline (all False while the hull is not ``usable``)."""
        phis = np.asarray(phis, dtype=float)
        if not self.usable():
            return np.zeros(phis.shape, bool)
        return self.seen[self._bin(phis)] & (ray_exit(self.outline, phis.reshape(-1)).reshape(phis.shape) > 0.0)

    def covered(self, phi_from: float, dphi: float) -> bool:
        """Every sector from ``phi_from`` over ``dphi`` (rad, either sign) holds a contact point."""
        n = int(abs(dphi) // (self.bin_rad / 2)) + 2
        return bool(self.covered_at(phi_from + np.linspace(0.0, dphi, n)).all())

    def entry(self, start: np.ndarray, direction: np.ndarray, touched_only: bool = True) -> np.ndarray | None:
        """Where the push line ``start + s direction`` enters the outline (body frame), or None when it
        misses it or (``touched_only``) enters it farther than ``gap_m`` from every contact point (an
        untouched part: the outline's extension there bounds a convex object, not a concave one)."""
        s = line_entry(self.outline, np.asarray(start, float), np.asarray(direction, float))
        if s is None:
            return None
        p = np.asarray(start, float) + s * np.asarray(direction, float)
        near = not touched_only or np.hypot(*(self.points - p).T).min() <= self.gap_m
        return p if near else None

    def depth(self, points: np.ndarray) -> np.ndarray:
        """Depth ``(n,)`` (m) of points inside the plain hull of the contacts (<= 0 on or outside it)."""
        return -_signed_edge_distance(self.vertices, points)

    def outside_by(self, points: np.ndarray) -> np.ndarray:
        """Lower bound ``(n,)`` of each point's distance outside the outline (m; <= 0 inside): the
        largest signed distance to an edge line."""
        return _signed_edge_distance(self.outline, points)

    def clear_segment(self, a: np.ndarray, b: np.ndarray, tolerance_m: float = 2e-4, samples: int = 8) -> bool:
        """The segment from ``a`` (e.g. the pusher in contact, on the hull) to ``b`` does not enter the
        outline by more than ``tolerance_m`` (sliding along a face is fine)."""
        t = np.arange(1, samples + 1)[:, None] / samples
        pts = np.asarray(a, float)[None] * (1 - t) + np.asarray(b, float)[None] * t
        return bool((self.outside_by(pts) >= -tolerance_m).all())

    def route(self, a: np.ndarray, b: np.ndarray, margin_m: float, step_rad: float) -> list[np.ndarray]:
        """Body-frame points from ``a`` to ``b`` the shorter way round: radially from ``a`` to the route
        radius, along it in steps of ``step_rad``, then to ``b``. The route radius is the outline grown
        by ``margin_m`` where the sectors are covered, else at least ``cap_m`` (the executor's
        clearance circle, which a reposition would use everywhere)."""
        G = self.grown(margin_m)
        phi_a, phi_b = math.atan2(a[1], a[0]), math.atan2(b[1], b[0])
        dphi = float(wrap_angle(phi_b - phi_a))
        n = int(abs(dphi) // step_rad) + 1
        phis = phi_a + dphi * np.arange(0, n + 1) / n
        radii = ray_exit(G, phis)
        radii = np.where(self.covered_at(phis) & (radii > 0.0), radii, np.maximum(radii, self._cap))
        pts = [r * np.array([math.cos(p), math.sin(p)]) for p, r in zip(phis, radii, strict=True)]
        if radii[0] <= math.hypot(*a):  # already outside: no step in towards the object
            pts = pts[1:]
        return pts + [np.asarray(b, float)]
