"""An object's outline seen by a round pusher: a union of discs and convex polygons (body frame, m).

Two queries, both batched over n pusher centres, for a pusher of radius ``clearance`` (> 0):

* ``first_contact(start, direction, clearance)``: how far a pusher centre moving along a ray travels
  before it touches the outline (inf when the ray passes by);
* ``nearest(points)``: the closest outline point of every pusher centre and its distance (the
  contact point, and the contact normal as the direction from the pusher centre to it).

The union is taken as its parts' union: a pusher outside every part touches the part nearest to it,
so both queries are minima over the parts. Pure NumPy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _ccw(polygon) -> np.ndarray:
    p = np.asarray(polygon, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
        raise ValueError("a polygon needs at least 3 vertices (V x 2)")
    x, y = p[:, 0], p[:, 1]
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    if area2 == 0.0:
        raise ValueError("a polygon must span an area")
    return p if area2 > 0 else p[::-1].copy()


@dataclass(frozen=True, eq=False)
class Contour:
    """``discs`` (D, 3) rows (cx, cy, radius); ``polygons`` convex, any orientation (stored CCW)."""

    discs: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    polygons: tuple[np.ndarray, ...] = ()

    def __post_init__(self):
        discs = np.asarray(self.discs, dtype=float).reshape(-1, 3)
        if (discs[:, 2] <= 0).any():
            raise ValueError("disc radii must be positive")
        object.__setattr__(self, "discs", discs)
        object.__setattr__(self, "polygons", tuple(_ccw(p) for p in self.polygons))
        if not len(discs) and not self.polygons:
            raise ValueError("a contour needs at least one disc or polygon")

    @property
    def max_radius(self) -> float:
        """The largest distance (m) of an outline point from the body-frame origin."""
        r = [float(np.hypot(*c[:2]) + c[2]) for c in self.discs]
        r += [float(np.hypot(p[:, 0], p[:, 1]).max()) for p in self.polygons]
        return max(r)

    def first_contact(self, start: np.ndarray, direction: np.ndarray, clearance: float) -> np.ndarray:
        """``(n,)`` travel s >= 0 (m) of the pusher centres ``start + s direction`` (unit directions,
        ``(n, 2)`` each) to their first contact, 0 for a start already in contact, inf for no contact."""
        s = np.full(len(start), np.inf)
        for cx, cy, r in self.discs:
            np.minimum(s, _ray_circle(start - (cx, cy), direction, r + clearance), out=s)
        for poly in self.polygons:
            np.minimum(s, _ray_rounded_polygon(start, direction, poly, clearance), out=s)
        return s

    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The closest outline points ``(n, 2)`` of ``points`` (n, 2) outside the outline and their
        distances ``(n,)`` (m)."""
        best_d = np.full(len(points), np.inf)
        best_q = np.zeros_like(points, dtype=float)
        for cx, cy, r in self.discs:
            rel = points - (cx, cy)
            norm = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-12)
            q = np.array([cx, cy]) + rel * (r / norm)[:, None]
            _keep_nearer(best_q, best_d, q, norm - r)
        for poly in self.polygons:
            q, d = _nearest_on_polygon(points, poly)
            _keep_nearer(best_q, best_d, q, d)
        return best_q, best_d


def _keep_nearer(best_q: np.ndarray, best_d: np.ndarray, q: np.ndarray, d: np.ndarray) -> None:
    nearer = d < best_d
    best_q[nearer] = q[nearer]
    best_d[nearer] = d[nearer]


def _ray_circle(rel: np.ndarray, direction: np.ndarray, radius: float) -> np.ndarray:
    """First s >= 0 with |rel + s d| = radius (rel: start minus centre), 0 inside, inf on a miss."""
    b = (rel * direction).sum(axis=1)
    q = (rel * rel).sum(axis=1) - radius * radius
    disc = b * b - q
    s = -b - np.sqrt(np.maximum(disc, 0.0))
    s = np.where((disc >= 0) & (s >= 0), s, np.inf)
    return np.where(q <= 0, 0.0, s)


def _ray_rounded_polygon(start: np.ndarray, direction: np.ndarray, poly: np.ndarray, r: float) -> np.ndarray:
    """First s >= 0 at which the ray reaches the CCW convex polygon grown by r (its edges pushed out
    by r, its vertices rounded), 0 for a start inside it, inf on a miss."""
    a = poly
    e = np.roll(poly, -1, axis=0) - a                        # (V, 2) edges
    length = np.hypot(e[:, 0], e[:, 1])
    normal = np.stack([e[:, 1], -e[:, 0]], axis=1) / length[:, None]  # outward for CCW
    a_out = a + r * normal
    rel = a_out[None, :, :] - start[:, None, :]              # (n, V, 2)
    dn = direction @ normal.T                                # (n, V)
    with np.errstate(divide="ignore", invalid="ignore"):
        s_edge = (rel * normal[None]).sum(axis=2) / dn
        hit = start[:, None, :] + s_edge[..., None] * direction[:, None, :]
        t = ((hit - a_out[None]) * e[None]).sum(axis=2) / (length * length)[None]
    s_edge = np.where((dn < 0) & (s_edge >= 0) & (t >= 0) & (t <= 1), s_edge, np.inf)
    s = s_edge.min(axis=1)
    for vertex in a:
        np.minimum(s, _ray_circle(start - vertex, direction, r), out=s)
    in_polygon = ((start[:, None, :] - a[None]) * normal[None]).sum(axis=2).max(axis=1) <= 0
    touching = in_polygon | (_nearest_on_polygon(start, poly)[1] <= r)
    return np.where(touching, 0.0, s)


def _nearest_on_polygon(points: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = poly
    e = np.roll(poly, -1, axis=0) - a
    rel = points[:, None, :] - a[None]                       # (n, V, 2)
    t = np.clip((rel * e[None]).sum(axis=2) / (e * e).sum(axis=1)[None], 0.0, 1.0)
    q = a[None] + t[..., None] * e[None]                     # (n, V, 2)
    d = np.hypot(points[:, None, 0] - q[..., 0], points[:, None, 1] - q[..., 1])
    k = d.argmin(axis=1)
    rows = np.arange(len(points))
    return q[rows, k], d[rows, k]
