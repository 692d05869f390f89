"""Footprints seen from above: the convex regions of an object's parts on a horizontal plane.

A box part covers its rotated rectangle, a cylinder its disc and a mesh part the convex hull of its
vertices within MESH_FACE_TOL_M of its lowest (or, for the top face, highest) point: Bullet collides a
mesh of a moving body as the convex hull of its vertices, and that hull rests on exactly that face.
The footprint of an object is the union of the bottom regions of the parts resting on the table.
Pure NumPy/SciPy, object frame, metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, QhullError

REST_TOL_M = 1e-6            # a part whose bottom is this close to z = 0 rests on the table
MESH_FACE_TOL_M = 0.002      # mesh vertices this close to the lowest / highest one form its bottom / top face
DISC_OUTLINE_VERTICES = 128  # a disc's outline polygon (for convex hulls only: containment is exact)
INSIDE_TOL = 1e-9            # relative tolerance of the containment tests


@dataclass(frozen=True, eq=False)
class Region:
    """A convex region of the plane: a disc (``radius`` > 0 around ``centre``) or a CCW ``polygon``."""

    centre: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.0
    polygon: np.ndarray | None = None  # V x 2, counter-clockwise

    def contains(self, pts: np.ndarray, tol_m: float = 0.0) -> np.ndarray:
        """Which of the N x 2 points lie inside (or within ``tol_m`` of) the region."""
        pts = np.atleast_2d(pts)
        if self.polygon is None:
            r = self.radius + tol_m
            return ((pts - np.array(self.centre)) ** 2).sum(axis=1) <= r * r * (1 + INSIDE_TOL)
        a = self.polygon
        edge = np.roll(a, -1, axis=0) - a
        length = np.linalg.norm(edge, axis=1)
        rel = pts[:, None, :] - a[None, :, :]
        # signed distance to the left of every edge: >= 0 inside a CCW polygon
        dist = (edge[None, :, 0] * rel[:, :, 1] - edge[None, :, 1] * rel[:, :, 0]) / length[None, :]
        return (dist >= -tol_m - INSIDE_TOL * length.max()).all(axis=1)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        if self.polygon is None:
            c = np.array(self.centre)
            return c - self.radius, c + self.radius
        return self.polygon.min(axis=0), self.polygon.max(axis=0)

    def outline(self) -> np.ndarray:
        """Vertices of the region's outline (a disc: an inscribed polygon of DISC_OUTLINE_VERTICES)."""
        if self.polygon is not None:
            return self.polygon
        a = 2 * math.pi * np.arange(DISC_OUTLINE_VERTICES) / DISC_OUTLINE_VERTICES
        return np.array(self.centre) + self.radius * np.stack([np.cos(a), np.sin(a)], axis=1)

    def area(self) -> float:
        if self.polygon is None:
            return math.pi * self.radius ** 2
        x, y = self.polygon[:, 0], self.polygon[:, 1]
        return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def read_obj_vertices(path: str | Path) -> np.ndarray:
    """The vertices (``v x y z`` lines) of a Wavefront .obj file, N x 3; ValueError if it has none."""
    verts = []
    for number, line in enumerate(Path(path).read_text().splitlines(), start=1):
        fields = line.split()
        if fields and fields[0] == "v":
            try:
                verts.append([float(v) for v in fields[1:4]])
            except ValueError as exc:
                raise ValueError(f"line {number}: a vertex needs 3 numbers") from exc
            if len(verts[-1]) != 3:
                raise ValueError(f"line {number}: a vertex needs 3 numbers")
    if len(verts) < 4:
        raise ValueError("a mesh needs at least 4 vertices")
    return np.array(verts)


def convex_polygon(points: np.ndarray) -> np.ndarray | None:
    """The convex hull of N x 2 points as a CCW polygon, or None when the points span no area."""
    try:
        hull = ConvexHull(points)
    except QhullError:
        return None
    return points[hull.vertices]  # SciPy lists 2-d hull vertices counter-clockwise


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def part_region(part, face: str = "bottom") -> Region | None:
    """The region a part covers on the plane of its bottom (or top) face, object frame; None for a
    mesh whose face spans no area (a mesh standing on an edge or a point)."""
    offset = np.array(part.offset_m[:2])
    if part.kind == "cylinder":
        return Region(centre=(float(offset[0]), float(offset[1])), radius=part.size_m[0] / 2)
    if part.kind == "box":
        hx, hy = part.size_m[0] / 2, part.size_m[1] / 2
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    else:
        v = part.mesh_vertices
        z = v[:, 2]
        on_face = z <= z.min() + MESH_FACE_TOL_M if face == "bottom" else z >= z.max() - MESH_FACE_TOL_M
        local = convex_polygon(v[on_face, :2])
        if local is None:
            return None
    return Region(polygon=local @ _rot(part.yaw_rad).T + offset)


def resting_parts(parts) -> list[int]:
    """Indices of the parts whose bottom rests on the table (z = 0 of the object frame)."""
    return [i for i, p in enumerate(parts) if abs(p.bottom_z) <= REST_TOL_M]


def union_contains(regions: list[Region], pts: np.ndarray, tol_m: float = 0.0) -> np.ndarray:
    inside = np.zeros(len(np.atleast_2d(pts)), dtype=bool)
    for r in regions:
        inside |= r.contains(pts, tol_m)
    return inside


def hull_contains(regions: list[Region], xy: np.ndarray, tol_m: float = 1e-9) -> bool:
    """Whether the point lies inside the convex hull of the union of the regions."""
    hull = ConvexHull(np.concatenate([r.outline() for r in regions]))
    # hull.equations: n . x + d <= 0 inside, with |n| = 1
    return bool((hull.equations[:, :2] @ np.asarray(xy, dtype=float) + hull.equations[:, 2] <= tol_m).all())


def lattice(regions: list[Region], spacing_m: float) -> np.ndarray:
    """Cell centres of a lattice over the regions' bounding box whose cells are at most ``spacing_m``
    on a side (the box divided into whole cells, so a rectangle along the axes is covered exactly),
    kept where they lie inside the union; symmetric about the box centre."""
    lo = np.min([r.bounds()[0] for r in regions], axis=0)
    hi = np.max([r.bounds()[1] for r in regions], axis=0)
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    n = np.maximum(1, np.ceil((hi - lo) / spacing_m - 1e-9)).astype(int)
    ux = (2 * np.arange(n[0]) + 1 - n[0]) / n[0]  # cell centres in (-1, 1), exactly symmetric
    uy = (2 * np.arange(n[1]) + 1 - n[1]) / n[1]
    gx, gy = np.meshgrid(centre[0] + ux * half[0], centre[1] + uy * half[1], indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    return pts[union_contains(regions, pts)]
