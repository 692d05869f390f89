"""Where a reset may put an object: its origin inside the pusher's workspace (boundary included), the
whole object on the table top, and a heading within one turn either way.

Pure and cheap, so the endpoint checks a reset in its Zenoh callback before the scene is touched.
"""

from __future__ import annotations

import math

from unopush.core.workspace import Workspace
from unopush.endpoint.guard import outside_reason

from unopush_sim.config import SceneConfig
from unopush_sim.spec import ObjectSpec

MAX_ABS_THETA_RAD = 2 * math.pi


def object_radius_m(spec: ObjectSpec) -> float:
    """Radius (m) of a disc around the object's origin that holds every part's footprint."""
    return max(math.hypot(*part.offset_m[:2]) + math.hypot(*part.size_m[:2]) / 2 for part in spec.parts)


def table_bounds(scene: SceneConfig) -> tuple[tuple[float, float], tuple[float, float]]:
    """The table top's x and y intervals (m) in the table frame."""
    sx, sy, _ = scene.table_size_m
    cx = scene.table_center_x_m
    return (cx - sx / 2, cx + sx / 2), (-sy / 2, sy / 2)


def placement_reason(spec: ObjectSpec, pose: tuple[float, float, float], workspace: Workspace,
                     scene: SceneConfig) -> str | None:
    """None if ``spec`` may be put at ``pose`` (x, y, theta), else the reason, naming the field ``pose``."""
    x, y, theta = (float(v) for v in pose)
    if not all(math.isfinite(v) for v in (x, y, theta)):
        return "pose: must be finite"
    if abs(theta) > MAX_ABS_THETA_RAD:
        return f"pose: theta {theta:.4g} rad is beyond +-2 pi"
    why = outside_reason(workspace, x, y)
    if why:
        (x0, x1), (y0, y1) = workspace.bounds
        return (f"pose: ({x:.4g}, {y:.4g}) m is {why} (x in [{x0:g}, {x1:g}], y in [{y0:g}, {y1:g}] m)")
    r = object_radius_m(spec)
    (tx0, tx1), (ty0, ty1) = table_bounds(scene)
    if not (tx0 <= x - r and x + r <= tx1 and ty0 <= y - r and y + r <= ty1):
        return f"pose: the object (radius {r:.3f} m) at ({x:.4g}, {y:.4g}) m would hang over the table's edge"
    return None
