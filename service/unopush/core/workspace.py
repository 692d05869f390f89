"""The workspace: the region of the table where the pusher may go (table frame, metres). Pure, no I/O.

One immutable value type, :class:`Workspace`, used by every party that checks or enforces it: the
endpoints' command guard refuses points outside it, the service refuses goals whose reference
leaves it and clamps every path into it, the executor keeps its targets inside it.

A workspace is a convex polygon with counter-clockwise vertices: convex so that every operation,
the inset by a margin included, is exact and simple (a reachable region that is not convex is
described by a convex polygon inside it). Axis-aligned rectangles (the sim's and the Franka
cell's) are special-cased throughout so they give exactly the floats of plain interval
arithmetic: an inset rectangle has the vertices ``x0 + m, x1 - m, ...``, ``clamp`` is
``np.clip(P, lo, hi)``, ``contains`` is ``x0 <= x <= x1 and y0 <= y <= y1``. Other polygons:
``contains`` tests the point against every edge's half-plane, counting the boundary (within
``BOUNDARY_TOL_M``) as inside, ``clamp`` moves outside points to the nearest boundary point,
``inset`` moves every edge inward along its normal (edges that vanish drop out).

The three margins every caller uses are named here, so their difference is explicit.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

# Margins (m) inside the workspace: the endpoint refuses any point outside, so the service keeps its
# commands a little inside, and the executor keeps its targets further inside than the service's
# clamp (so the clamp does not move them).
EXECUTION_MARGIN_M = 0.003      # the executor's pusher targets (ExecutionConfig.workspace_margin_m)
SERVICE_CLAMP_MARGIN_M = 0.002  # every path the service sends is clamped this far inside
GOAL_MARGIN_M = 0.0             # a goal's reference must lie inside the workspace itself

# A polygon point this close to an edge counts as inside, so clamped points test inside despite rounding.
BOUNDARY_TOL_M = 1e-12
_PARALLEL_EPS = 1e-12           # |direction| component below which a ray is parallel to an axis (rectangles)

Point = tuple[float, float]
Bounds = tuple[tuple[float, float], tuple[float, float]]


def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


def _turns_left(e0: Point, e1: Point) -> bool:
    """For an axis-aligned edge followed by a perpendicular one: whether the turn is counter-clockwise
    (by signs, not by the cross product, which underflows for tiny rectangles)."""
    if e0[1] == 0:  # horizontal, then vertical: cross = dx0 * dy1
        return (e0[0] > 0) == (e1[1] > 0)
    return (e0[1] > 0) != (e1[0] > 0)  # vertical, then horizontal: cross = -dy0 * dx1


def _check_convex_ccw(vs: tuple[Point, ...]) -> None:
    """Raise ValueError unless ``vs`` is a convex polygon with counter-clockwise vertices: every turn
    to the left (or straight on), once around (the turns add up to one full turn: no star)."""
    n = len(vs)
    if n < 3:
        raise ValueError(f"a workspace needs at least 3 vertices, got {n}")
    edges = [(vs[(i + 1) % n][0] - vs[i][0], vs[(i + 1) % n][1] - vs[i][1]) for i in range(n)]
    if any(e == (0.0, 0.0) for e in edges):
        k = next(i for i, e in enumerate(edges) if e == (0.0, 0.0))
        raise ValueError(f"vertices {k} and {(k + 1) % n} coincide")
    turning = 0.0
    for i in range(n):
        (ax, ay), (bx, by) = edges[i - 1], edges[i]
        cross, dot = _cross(ax, ay, bx, by), ax * bx + ay * by
        if cross < 0:
            raise ValueError(f"the polygon turns right at vertex {i}: vertices must be counter-clockwise "
                             "and the polygon convex")
        if cross == 0 and dot < 0:
            raise ValueError(f"the boundary turns back on itself at vertex {i}")
        turning += math.atan2(cross, dot)
    if not math.isclose(turning, 2 * math.pi, rel_tol=1e-9):
        raise ValueError("the boundary winds more than once around: the polygon is not simple")


@dataclass(frozen=True)
class Workspace:
    """A convex polygon of allowed pusher positions (table frame, m), counter-clockwise vertices.

    Build it with :meth:`rectangle` or :meth:`polygon`. ``bounds`` is ``((x0, x1), (y0, y1))``;
    ``is_rectangle`` is True for an axis-aligned rectangle (which then *is* its bounds)."""

    vertices: tuple[Point, ...]
    bounds: Bounds = field(init=False, compare=False, repr=False)
    is_rectangle: bool = field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        vs = tuple(_point(v, i) for i, v in enumerate(self.vertices))
        n = len(vs)
        edges = [(vs[(i + 1) % n][0] - vs[i][0], vs[(i + 1) % n][1] - vs[i][1]) for i in range(n)]
        # four axis-aligned edges, alternately horizontal and vertical (so closing makes opposite edges
        # equal), turning left: a counter-clockwise rectangle, nothing more to check
        rectangle = (n == 4 and all((dx == 0) != (dy == 0) for dx, dy in edges)
                     and all((edges[i][0] == 0) != (edges[i - 1][0] == 0) for i in range(4))
                     and _turns_left(edges[0], edges[1]))
        if not rectangle:
            _check_convex_ccw(vs)
        xs, ys = [v[0] for v in vs], [v[1] for v in vs]
        set_ = object.__setattr__  # frozen: derived fields are set once here
        set_(self, "vertices", vs)
        set_(self, "bounds", ((min(xs), max(xs)), (min(ys), max(ys))))
        set_(self, "is_rectangle", rectangle)

    # -- construction -----------------------------------------------------------------------------

    @classmethod
    def rectangle(cls, x: Sequence[float], y: Sequence[float]) -> Workspace:
        """The axis-aligned rectangle ``x[0] <= x <= x[1]``, ``y[0] <= y <= y[1]``."""
        (x0, x1), (y0, y1) = _interval(x, "x"), _interval(y, "y")
        return cls(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))

    @classmethod
    def polygon(cls, vertices: Iterable[Sequence[float]]) -> Workspace:
        """A convex polygon from its counter-clockwise vertices (an axis-aligned one is a rectangle)."""
        return cls(tuple(vertices))

    @classmethod
    def from_dict(cls, data: Any) -> Workspace:
        """From ``{"x": [x0, x1], "y": [y0, y1]}`` (a rectangle) or ``{"polygon": [[x, y], ...]}``."""
        if not isinstance(data, dict):
            raise ValueError(f"a workspace must be an object, got {data!r}")
        keys = set(data)
        if keys == {"polygon"}:
            if not isinstance(data["polygon"], list):
                raise ValueError("polygon: expected a list of [x, y] vertices")
            return cls.polygon(data["polygon"])
        if keys == {"x", "y"}:
            return cls.rectangle(data["x"], data["y"])
        raise ValueError(f"a workspace is {{x: [min, max], y: [min, max]}} or {{polygon: [[x, y], ...]}}, "
                         f"got the keys {sorted(keys)}")

    def to_dict(self) -> dict[str, Any]:
        """``{"x": [x0, x1], "y": [y0, y1]}`` for a rectangle, else ``{"polygon": [[x, y], ...]}``."""
        if self.is_rectangle:
            (x0, x1), (y0, y1) = self.bounds
            return {"x": [x0, x1], "y": [y0, y1]}
        return {"polygon": [list(v) for v in self.vertices]}

    # -- views ------------------------------------------------------------------------------------

    @property
    def x(self) -> tuple[float, float]:
        """The interval the workspace spans on x (min, max)."""
        return self.bounds[0]

    @property
    def y(self) -> tuple[float, float]:
        """The interval the workspace spans on y (min, max)."""
        return self.bounds[1]

    # -- queries ----------------------------------------------------------------------------------

    def contains(self, x: float, y: float) -> bool:
        """Whether (x, y) lies inside or on the boundary."""
        if self.is_rectangle:
            (x0, x1), (y0, y1) = self.bounds
            return bool(x0 <= x <= x1 and y0 <= y <= y1)
        return bool(self.contains_points(np.array([[x, y]], dtype=float))[0])

    def contains_points(self, points: np.ndarray) -> np.ndarray:
        """(n,) bool: which of the (n, 2) points lie inside or on the boundary."""
        P = np.asarray(points, dtype=float).reshape(-1, 2)
        px, py = P[:, 0], P[:, 1]
        if self.is_rectangle:
            (x0, x1), (y0, y1) = self.bounds
            return (x0 <= px) & (px <= x1) & (y0 <= py) & (py <= y1)
        # convex: inside every edge's half-plane (left of the edge), within BOUNDARY_TOL_M
        A, E = self._edge_arrays()
        cross = E[None, :, 0] * (py[:, None] - A[None, :, 1]) - E[None, :, 1] * (px[:, None] - A[None, :, 0])
        return np.all(cross >= -BOUNDARY_TOL_M * np.hypot(E[:, 0], E[:, 1])[None, :], axis=1)

    def outside_distance(self, points: np.ndarray) -> np.ndarray:
        """How far (m, >= 0) each point of ``points (..., 2)`` lies beyond the workspace: the largest
        distance past one of its edge lines (0 inside; exact beside an edge, a lower bound beyond a
        corner, which is all a cost needs). Shape ``points.shape[:-1]``."""
        P = np.asarray(points)
        A, E = self._edge_arrays()
        n = np.hypot(E[:, 0], E[:, 1])
        # left of each counter-clockwise edge is inside: -cross / |E| is the distance past it
        past = (E[:, 1] * (P[..., 0, None] - A[:, 0]) - E[:, 0] * (P[..., 1, None] - A[:, 1])) / n
        return np.maximum(past.max(axis=-1), 0.0)

    def clamp(self, points: np.ndarray) -> np.ndarray:
        """The nearest point inside for each of the (n, 2) points (inside points unchanged); for a
        rectangle exactly ``np.clip(points, (x0, y0), (x1, y1))``."""
        if self.is_rectangle:
            (x0, x1), (y0, y1) = self.bounds
            return np.clip(points, [x0, y0], [x1, y1])
        P = np.asarray(points, dtype=float)
        flat = P.reshape(-1, 2)
        out = flat.copy()
        outside = ~self.contains_points(flat)
        if outside.any():
            out[outside] = self._nearest_on_boundary(flat[outside])[0]
        return out.reshape(P.shape)

    def ray_entry(self, start: np.ndarray, direction: np.ndarray, max_s: float) -> np.ndarray | None:
        """The first point of ``start + s * direction`` (0 <= s <= max_s) inside, None if there is none.
        Rectangles: the slab method (the executor's original arithmetic)."""
        if not self.is_rectangle:
            return self._polygon_ray_entry(np.asarray(start, dtype=float), np.asarray(direction, dtype=float), max_s)
        (x0, x1), (y0, y1) = self.bounds
        lo, hi = 0.0, max_s
        for a, d, lo_b, hi_b in ((start[0], direction[0], x0, x1), (start[1], direction[1], y0, y1)):
            if abs(d) < _PARALLEL_EPS:
                if not lo_b <= a <= hi_b:
                    return None
                continue
            s1, s2 = (lo_b - a) / d, (hi_b - a) / d
            lo, hi = max(lo, min(s1, s2)), min(hi, max(s1, s2))
        return start + direction * lo if lo <= hi else None

    # -- derived workspaces -----------------------------------------------------------------------

    def inset(self, margin_m: float) -> Workspace:
        """The workspace shrunk by ``margin_m`` on every side (grown if negative). A rectangle gives
        exactly ``rectangle((x0 + m, x1 - m), (y0 + m, y1 - m))``; a polygon's edges move inward along
        their normals. ValueError if nothing is left."""
        m = float(margin_m)
        if self.is_rectangle:
            (x0, x1), (y0, y1) = self.bounds
            if not (x0 + m < x1 - m and y0 + m < y1 - m):
                raise ValueError(f"a margin of {m:g} m leaves no workspace of {self.to_dict()}")
            return Workspace.rectangle((x0 + m, x1 - m), (y0 + m, y1 - m))
        if m == 0.0:
            return self
        vs = _clip_inset(self.vertices, m) if m > 0 else _miter_outset(self.vertices, m)
        try:
            return Workspace(tuple(vs))
        except ValueError as exc:
            raise ValueError(f"a margin of {m:g} m leaves no workspace: {exc}") from None

    # -- polygon internals ------------------------------------------------------------------------

    def _edge_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        A = np.asarray(self.vertices, dtype=float)
        return A, np.roll(A, -1, axis=0) - A

    def _nearest_on_boundary(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For (n, 2) points: the nearest boundary points (n, 2) and their distances (n,)."""
        A, E = self._edge_arrays()
        rel = P[:, None, :] - A[None, :, :]                              # (n, m, 2)
        t = np.clip((rel * E[None]).sum(-1) / (E * E).sum(-1)[None], 0.0, 1.0)
        Q = A[None] + t[..., None] * E[None]
        d = np.hypot(*(P[:, None, :] - Q).transpose(2, 0, 1))           # (n, m)
        k = np.argmin(d, axis=1)
        rows = np.arange(len(P))
        return Q[rows, k], d[rows, k]

    def _polygon_ray_entry(self, start: np.ndarray, direction: np.ndarray, max_s: float) -> np.ndarray | None:
        if self.contains(start[0], start[1]):
            return start
        best = math.inf
        for a, e in zip(*self._edge_arrays(), strict=True):
            rel = a - start
            denom = _cross(direction[0], direction[1], e[0], e[1])
            if denom != 0.0:
                s = _cross(rel[0], rel[1], e[0], e[1]) / denom
                t = _cross(rel[0], rel[1], direction[0], direction[1]) / denom
                if 0.0 <= t <= 1.0 and 0.0 <= s <= max_s:
                    best = min(best, s)
            elif _cross(rel[0], rel[1], direction[0], direction[1]) == 0.0:  # along the edge's line
                dd = float(direction @ direction)
                for s in (float(rel @ direction) / dd, float((rel + e) @ direction) / dd):
                    if 0.0 <= s <= max_s:
                        best = min(best, s)
        return start + direction * best if math.isfinite(best) else None


_NUMBER_TYPES = (int, float, np.integer, np.floating)


def _pair(v: Any, what: str, shape: str) -> tuple[float, float]:
    """Two finite numbers from a 2-sequence (no bools, no strings), else ValueError naming ``what``."""
    if isinstance(v, str | bytes) or not isinstance(v, tuple | list | np.ndarray) or len(v) != 2:
        raise ValueError(f"{what}: expected {shape}, got {v!r}")
    a, b = v
    numbers = isinstance(a, _NUMBER_TYPES) and isinstance(b, _NUMBER_TYPES)
    if isinstance(a, bool) or isinstance(b, bool) or not numbers:
        raise ValueError(f"{what}: expected two numbers, got {v!r}")
    a, b = float(a), float(b)
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{what}: expected finite numbers, got {v!r}")
    return a, b


def _point(v: Any, i: int) -> Point:
    return _pair(v, f"vertex {i}", "[x, y]")


def _interval(v: Any, name: str) -> tuple[float, float]:
    lo, hi = _pair(v, name, "[min, max]")
    if not lo < hi:
        raise ValueError(f"{name}: expected [min, max] with min < max, got {v!r}")
    return lo, hi


def _inward_lines(vs: tuple[Point, ...]) -> list[tuple[np.ndarray, float]]:
    """Per edge of a counter-clockwise polygon: its unit inward normal n and n . (a point of the edge)."""
    out = []
    for i, a in enumerate(vs):
        b = vs[(i + 1) % len(vs)]
        ex, ey = b[0] - a[0], b[1] - a[1]
        n = np.array([-ey, ex]) / math.hypot(ex, ey)
        out.append((n, float(n @ np.asarray(a))))
    return out


def _clip_inset(vs: tuple[Point, ...], m: float) -> list[Point]:
    """Convex ``vs`` intersected with every edge's half-plane moved ``m`` > 0 inward (Sutherland-Hodgman):
    edges that vanish under a large margin drop out."""
    poly = [np.asarray(v, dtype=float) for v in vs]
    for n, c in _inward_lines(vs):
        level = c + m
        out: list[np.ndarray] = []
        for i, p in enumerate(poly):
            q = poly[(i + 1) % len(poly)]
            fp, fq = float(n @ p) - level, float(n @ q) - level
            if fp >= 0:
                out.append(p)
            if (fp >= 0) != (fq >= 0):
                out.append(p + (q - p) * (fp / (fp - fq)))
        poly = out
        if len(poly) < 3:
            return [tuple(p) for p in poly]
    return _dedupe([(float(p[0]), float(p[1])) for p in poly])


def _miter_outset(vs: tuple[Point, ...], m: float) -> list[Point]:
    """Convex ``vs`` grown by ``-m`` > 0: each vertex where its two edges' offset lines meet."""
    lines = _inward_lines(vs)
    out = []
    for i, v in enumerate(vs):
        (n1, c1), (n2, c2) = lines[i - 1], lines[i]
        det = _cross(n1[0], n1[1], n2[0], n2[1])
        if abs(det) < 1e-12:  # a straight vertex: both edges on one line
            p = np.asarray(v) + n1 * m
        else:
            p = np.linalg.solve(np.array([n1, n2]), np.array([c1 + m, c2 + m]))
        out.append((float(p[0]), float(p[1])))
    return out


def _dedupe(vs: list[Point]) -> list[Point]:
    """Drop vertices within BOUNDARY_TOL_M of the previous one (clipping repeats shared corners), then
    those where the boundary goes straight on (rounding could make them turn right by a hair)."""
    out: list[Point] = []
    for v in vs:
        if not out or math.dist(out[-1], v) > BOUNDARY_TOL_M:
            out.append(v)
    while len(out) > 1 and math.dist(out[0], out[-1]) <= BOUNDARY_TOL_M:
        out.pop()
    i = 0
    while len(out) > 3 and i < len(out):
        a, b, c = out[i - 1], out[i], out[(i + 1) % len(out)]
        e1, e2 = (b[0] - a[0], b[1] - a[1]), (c[0] - b[0], c[1] - b[1])
        if abs(_cross(*e1, *e2)) <= 1e-12 * math.hypot(*e1) * math.hypot(*e2):
            out.pop(i)
        else:
            i += 1
    return out


def clamp_to_workspace(path: np.ndarray, workspace: Workspace | None,
                       margin_m: float = SERVICE_CLAMP_MARGIN_M) -> np.ndarray:
    """Repositioning routes on the virtual circle may leave the workspace near its edges; the service
    clamps every path ``margin_m`` inside (the endpoint would refuse the whole command) rather than
    abort the goal. None: no workspace known, the path unchanged. For a rectangle exactly the
    runner's original ``np.clip(path, [x0 + m, y0 + m], [x1 - m, y1 - m])``."""
    if workspace is None:
        return path
    return workspace.inset(margin_m).clamp(path)
