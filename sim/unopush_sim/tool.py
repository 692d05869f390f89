"""A tool held by the pusher: a small box or upright cylinder rigidly fixed at the pusher tip.

``unopush sim --tool box:SXxSYxSZ[@DX,DY,YAW]`` or ``cylinder:DIAMETERxHEIGHT[@DX,DY,YAW]`` (m, m, rad):
the tool's centre sits at the tip (at push height), moved by (DX, DY) and turned by YAW in the table
frame; the pusher keeps its orientation (pointing down, fixed yaw), so the tool does too. It is part
of the pusher rod's collision (the rod's tip sphere stays, usually inside the tool), so it touches
what the rod touches, frictionless like the rod's contacts with objects (their lateral friction is 0).
The service is not told: it still plans for the rod's radius (``EndpointInfo.pusher_radius_m``), so
the contact geometry is unmodelled. The tool must clear the table at push height.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from unopush.errors import SpecError

TOOL_COLOR = "0.75 0.2 0.6 1"
TABLE_CLEARANCE_M = 0.002
_TOOL = re.compile(r"^(box|cylinder):([0-9.]+(?:x[0-9.]+)+)(?:@(.+))?$")


@dataclass(frozen=True)
class ToolSpec:
    kind: str                               # "box" | "cylinder"
    size_m: tuple[float, float, float]      # box: x y z; cylinder: diameter diameter height
    offset_xy_m: tuple[float, float] = (0.0, 0.0)   # tool centre from the tip, table frame
    yaw_rad: float = 0.0
    text: str = ""

    @property
    def height_m(self) -> float:
        return self.size_m[2]


def parse_tool(text: str) -> ToolSpec:
    """``box:SXxSYxSZ[@DX,DY,YAW]`` or ``cylinder:DxH[@DX,DY,YAW]`` (module doc), or SpecError."""
    m = _TOOL.match(text.strip())
    if not m:
        raise SpecError(f"{text!r}: a tool is box:SXxSYxSZ or cylinder:DIAMETERxHEIGHT, optionally @DX,DY,YAW", "tool")
    kind, dims = m.group(1), [float(v) for v in m.group(2).split("x")]
    if kind == "box" and len(dims) != 3 or kind == "cylinder" and len(dims) != 2:
        raise SpecError(f"{text!r}: a box tool has 3 sizes, a cylinder tool 2 (diameter, height)", "tool")
    if not all(0.002 <= d <= 0.2 for d in dims):
        raise SpecError(f"{text!r}: tool sizes are in [0.002, 0.2] m", "tool")
    size = (dims[0], dims[1], dims[2]) if kind == "box" else (dims[0], dims[0], dims[1])
    at = (0.0, 0.0, 0.0)
    if m.group(3):
        try:
            at = tuple(float(v) for v in m.group(3).split(","))
        except ValueError:
            at = ()
        if len(at) != 3 or not all(math.isfinite(v) and abs(v) < 10 for v in at):
            raise SpecError(f"{text!r}: the tool's placement is @DX,DY,YAW (m, m, rad)", "tool")
    return ToolSpec(kind, size, (at[0], at[1]), at[2], text)


def tool_problem(tool: ToolSpec, push_height_m: float) -> str | None:
    """Why the tool cannot be used at this push height (it would touch the table), or None."""
    if tool.height_m / 2 + TABLE_CLEARANCE_M > push_height_m:
        return (f"the tool is {tool.height_m} m high: centred at the push height {push_height_m} m it must be at "
                f"most {2 * (push_height_m - TABLE_CLEARANCE_M):.3f} m high to clear the table")
    return None


def _geometry(tool: ToolSpec) -> str:
    if tool.kind == "box":
        return f'<box size="{tool.size_m[0]} {tool.size_m[1]} {tool.size_m[2]}"/>'
    return f'<cylinder radius="{tool.size_m[0] / 2}" length="{tool.size_m[2]}"/>'


def urdf_elements(tool: ToolSpec, tip_z: float) -> str:
    """The tool's <collision> and <visual> for the pusher link of the Panda URDF. That link points
    down (roll pi: link y = table -y, link z = table -z) with the tip at link z = ``tip_z``."""
    dx, dy = tool.offset_xy_m
    origin = f'<origin xyz="{dx} {-dy} {tip_z}" rpy="0 0 {-tool.yaw_rad}"/>'
    geometry = _geometry(tool)
    return (f'<collision>{origin}<geometry>{geometry}</geometry></collision>'
            f'<visual>{origin}<geometry>{geometry}</geometry>'
            f'<material name="tool"><color rgba="{TOOL_COLOR}"/></material></visual>')


def free_pusher_shapes(p, cid: int, tool: ToolSpec, radius_m: float, length_m: float) -> tuple[int, int]:
    """Collision (tip sphere + tool) and visual (rod + tool) shapes of the free pusher body, whose
    frame is the rod's centre (table axes) with the tip ``length_m / 2`` below it."""
    dx, dy = tool.offset_xy_m
    tool_kind = p.GEOM_BOX if tool.kind == "box" else p.GEOM_CYLINDER
    half = [s / 2 for s in tool.size_m]
    orn = p.getQuaternionFromEuler([0, 0, tool.yaw_rad])
    col = p.createCollisionShapeArray([p.GEOM_SPHERE, tool_kind], radii=[radius_m, tool.size_m[0] / 2],
                                      halfExtents=[[0, 0, 0], half], lengths=[0, tool.size_m[2]],
                                      collisionFramePositions=[[0, 0, -length_m / 2], [dx, dy, -length_m / 2]],
                                      collisionFrameOrientations=[[0, 0, 0, 1], orn], physicsClientId=cid)
    vis = p.createVisualShapeArray([p.GEOM_CYLINDER, tool_kind], radii=[radius_m, tool.size_m[0] / 2],
                                   halfExtents=[[0, 0, 0], half], lengths=[length_m, tool.size_m[2]],
                                   rgbaColors=[[0.2, 0.2, 0.2, 1], [0.75, 0.2, 0.6, 1]],
                                   visualFramePositions=[[0, 0, 0], [dx, dy, -length_m / 2]],
                                   visualFrameOrientations=[[0, 0, 0, 1], orn], physicsClientId=cid)
    return col, vis
