"""A body-frame push repeated with the whole scene rotated by a world yaw: the isotropy check of the
friction model (used by tests/sim and `unopush bench sim`). Free kinematic pusher, no Panda."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from unopush_sim.config import SceneConfig
from unopush_sim.scene import Scene
from unopush_sim.spec import ObjectSpec


def back_x(spec: ObjectSpec) -> float:
    """The smallest x of any part (object frame): a push along +x starts behind it."""
    xs = []
    for part in spec.parts:
        if part.kind == "cylinder":
            xs.append(part.offset_m[0] - part.size_m[0] / 2)
            continue
        if part.kind == "box":
            hx, hy = part.size_m[0] / 2, part.size_m[1] / 2
            local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        else:
            local = part.mesh_vertices[:, :2]
        c, s = math.cos(part.yaw_rad), math.sin(part.yaw_rad)
        xs.append(part.offset_m[0] + float((local[:, 0] * c - local[:, 1] * s).min()))
    return min(xs)


def body_frame_push(spec: ObjectSpec, world_yaw: float, *, duration_s: float = 2.0, speed_mps: float = 0.05,
                    offset_y_m: float = 0.015, cfg: SceneConfig | None = None) -> tuple[float, float, float]:
    """Push along the object's +x axis from behind, ``offset_y_m`` off centre; return the object's
    motion (dx, dy, dtheta) expressed in its initial body frame."""
    cfg = replace(cfg or SceneConfig(), arm=False)
    scene = Scene(cfg)
    try:
        c, s = math.cos(world_yaw), math.sin(world_yaw)
        rot = np.array([[c, -s], [s, c]])
        scene.load_object(spec, (0.0, 0.0, world_yaw))
        start_b = np.array([back_x(spec) - cfg.pusher_radius_m - 0.003, offset_y_m])
        h = cfg.push_height_m
        first = np.array([*(rot @ start_b), h])
        scene.set_tip_target(first)
        scene._tip_prev = first.copy()  # start there (teleport before any contact)
        for _ in range(int(0.1 / cfg.dt)):  # settle
            scene.step()
        o0 = scene.object_state()
        n = int(duration_s / cfg.dt)
        for k in range(1, n + 1):
            b = start_b + np.array([speed_mps * k * cfg.dt, 0.0])
            scene.set_tip_target(np.array([*(rot @ b), h]))
            scene.step()
        for _ in range(int(0.5 / cfg.dt)):  # let it come to rest
            scene.step()
        o1 = scene.object_state()
    finally:
        scene.close()
    d = np.array([o1.x - o0.x, o1.y - o0.y])
    c0, s0 = math.cos(o0.theta), math.sin(o0.theta)
    db = np.array([[c0, s0], [-s0, c0]]) @ d
    dth = (o1.theta - o0.theta + math.pi) % (2 * math.pi) - math.pi
    return float(db[0]), float(db[1]), float(dth)
