"""Obstacle specs (PyBullet-free): ``SHAPE@X,Y,THETA`` as ``unopush sim --obstacle`` takes it.

SHAPE is ``box:SXxSYxSZ[:MASS_KG]``, ``cylinder:DIAMETERxHEIGHT[:MASS_KG]`` (m; default mass
``DEFAULT_MASS_KG``, table friction ``DEFAULT_TABLE_MU``) or a built-in object name / spec file; the
pose is the obstacle's frame in the table frame (m, m, rad). The bodies are built by ``obstacles.py``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from unopush.errors import SpecError

from unopush_sim import spec as specs

DEFAULT_MASS_KG = 0.1
DEFAULT_TABLE_MU = 0.4
OBSTACLE_COLOR = (0.25, 0.45, 0.8, 1.0)
_SHAPE = re.compile(r"^(box|cylinder):([0-9.]+(?:x[0-9.]+)+)(?::([0-9.]+))?$")


@dataclass(frozen=True)
class ObstacleSpec:
    text: str                           # as given (the status and the docs name obstacles by it)
    spec: specs.ObjectSpec
    pose: tuple[float, float, float]    # object frame in the table frame (m, m, rad)


def shape_data(kind: str, size: list[float], mass_kg: float) -> dict:
    """The spec JSON of a plain box or cylinder obstacle (the tag is required by specs but never drawn)."""
    if kind == "box" and len(size) != 3 or kind == "cylinder" and len(size) != 2:
        raise SpecError(f"a {kind} obstacle is {'SXxSYxSZ' if kind == 'box' else 'DIAMETERxHEIGHT'} (m)", "obstacle")
    if not all(0.005 <= s <= 0.3 for s in size):
        raise SpecError("obstacle sizes are in [0.005, 0.3] m", "obstacle")
    height, narrow = size[-1], min(size[:2]) if kind == "box" else size[0] / math.sqrt(2)
    return {"schema": 1, "name": f"obstacle-{kind}", "mass_kg": mass_kg, "com_offset_m": [0, 0, height / 2],
            "parts": [{"kind": kind, "size_m": size, "offset_m": [0, 0, height / 2], "color": list(OBSTACLE_COLOR)}],
            "friction": {"table_mu": DEFAULT_TABLE_MU, "pusher_mu": 0.0}, "pressure": {"kind": "uniform"},
            "tag": {"id": 586, "size_m": max(0.01, 0.5 * narrow)}}


def parse_obstacle(text: str) -> ObstacleSpec:
    """``SHAPE@X,Y,THETA`` (module doc) into a spec and a pose, or SpecError naming what is wrong."""
    shape, at, pose_text = text.rpartition("@")
    if not at or not shape:
        raise SpecError(f"{text!r}: an obstacle is SHAPE@X,Y,THETA", "obstacle")
    try:
        pose = tuple(float(v) for v in pose_text.split(","))
    except ValueError:
        pose = ()
    if len(pose) != 3 or not all(math.isfinite(v) for v in pose):
        raise SpecError(f"{text!r}: the pose is X,Y,THETA (m, m, rad)", "obstacle")
    m = _SHAPE.match(shape)
    if m:
        size = [float(v) for v in m.group(2).split("x")]
        mass = float(m.group(3)) if m.group(3) else DEFAULT_MASS_KG
        if not 0.001 <= mass <= 5.0:
            raise SpecError("an obstacle's mass is in [0.001, 5] kg", "obstacle")
        spec = specs.parse_spec(shape_data(m.group(1), size, mass))
    else:
        spec = specs.resolve(shape)
    return ObstacleSpec(text=text, spec=spec, pose=(pose[0], pose[1], pose[2]))


def obstacle_text(kind: str, size: tuple[float, ...], mass_kg: float, pose: tuple[float, float, float]) -> str:
    """The ``--obstacle`` argument of a plain obstacle (the studies write their layouts with it)."""
    dims = "x".join(f"{s:g}" for s in size)
    return f"{kind}:{dims}:{mass_kg:g}@{pose[0]:.4f},{pose[1]:.4f},{pose[2]:.4f}"
