"""The analytic push model of an object spec: ``unopush.core.analytic_model`` with the object's true
outline, pressure and friction (the comparison controller, docs/algorithm.md "Analytic model").

The pressure is the one the simulator applies (``ObjectSpec.support_xy`` / ``support_w``, made by
``pressure.py`` from the footprint); the outline is what a pusher at the push height touches: the
section at that height of every part spanning it (a box's rectangle, a cylinder's disc, a mesh's
convex hull cut there, as Bullet collides a mesh), or the footprint when no part reaches that high.
No PyBullet: the service builds the model from a goal's spec.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull, QhullError
from unopush.core.analytic_model import AnalyticPushModel, GridConfig
from unopush.core.contour import Contour

from unopush_sim.footprint import convex_polygon, part_region
from unopush_sim.spec import ObjectSpec, PartSpec, parse_spec

# the simulator's pusher (SceneConfig's defaults; not imported, so this module stays free of the
# endpoint's dependencies)
PUSH_HEIGHT_M = 0.02
PUSHER_RADIUS_M = 0.01


def _mesh_section(part: PartSpec, height_m: float) -> np.ndarray | None:
    """The section at ``height_m`` (object frame) of the convex hull of a mesh part, as a polygon."""
    c, s = math.cos(part.yaw_rad), math.sin(part.yaw_rad)
    v = part.mesh_vertices @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) + np.array(part.offset_m)
    try:
        hull = ConvexHull(v)
    except QhullError:
        return None
    tri = hull.simplices
    edges = np.unique(np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1), axis=0)
    points = []
    for a, b in edges:
        za, zb = v[a, 2] - height_m, v[b, 2] - height_m
        if za == zb == 0.0:
            points += [v[a, :2], v[b, :2]]
        elif za * zb <= 0.0 and za != zb:
            points.append(v[a, :2] + (v[b, :2] - v[a, :2]) * (za / (za - zb)))
    return convex_polygon(np.array(points)) if len(points) >= 3 else None


def _part_outline(part: PartSpec, height_m: float | None) -> tuple[str, Any] | None:
    """("disc", (cx, cy, r)) or ("polygon", V x 2) of a part at ``height_m``, or its bottom face (None)."""
    if part.kind == "mesh" and height_m is not None:
        poly = _mesh_section(part, height_m)
        return None if poly is None else ("polygon", poly)
    region = part_region(part, "bottom")
    if region is None:
        return None
    if region.polygon is None:
        return "disc", (*region.centre, region.radius)
    return "polygon", region.polygon


def contour_of(spec: ObjectSpec, push_height_m: float = PUSH_HEIGHT_M) -> Contour:
    """The outline a pusher at ``push_height_m`` touches (see the module doc)."""
    spanning = [p for p in spec.parts if p.bottom_z <= push_height_m <= p.top_z]
    height = push_height_m if spanning else None
    outlines = [_part_outline(p, height) for p in (spanning or spec.parts)]
    outlines = [o for o in outlines if o is not None]
    discs = [o[1] for o in outlines if o[0] == "disc"]
    polygons = tuple(o[1] for o in outlines if o[0] == "polygon")
    return Contour(discs=np.array(discs, dtype=float).reshape(-1, 3), polygons=polygons)


def analytic_model_for(spec: ObjectSpec, *, push_height_m: float = PUSH_HEIGHT_M, grid: GridConfig | None = None,
                       **geometry) -> AnalyticPushModel:
    """The analytic model of ``spec`` for a pusher at ``push_height_m``; ``geometry`` the other
    ``PushGeometry`` fields (pusher_radius_m defaults to the simulator's, push_distance_m etc. to the
    executor's defaults)."""
    fr = spec.friction
    geometry.setdefault("pusher_radius_m", PUSHER_RADIUS_M)
    return AnalyticPushModel.from_pressure(spec.support_xy, spec.support_w, fr.table_mu, fr.pusher_mu,
                                           contour_of(spec, push_height_m), grid,
                                           {"source": "analytic", "object": spec.name}, **geometry)


def analytic_model_from_data(data: dict[str, Any], **kwargs) -> AnalyticPushModel:
    """``analytic_model_for`` of a spec given as parsed JSON (``SpecError`` if it is invalid)."""
    return analytic_model_for(parse_spec(data), **kwargs)
