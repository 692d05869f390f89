"""Checks of a rendered scene against its camera model: project a table point through the
``camera_model`` intrinsics, and measure how far rendered black squares land from their projections."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p


def project(model: dict, xyz) -> np.ndarray:
    """Pixel (u, v) of the table point ``xyz`` through ``Scene.camera_model``'s intrinsics and pose."""
    k = np.array([[model["fx"], 0, model["cx"]], [0, model["fy"], model["cy"]], [0, 0, 1]])
    pc = np.linalg.inv(model["table_from_camera"]) @ np.array([*xyz, 1.0])
    uv = k @ pc[:3]
    return uv[:2] / uv[2]


def square_centroid_bias(scene, count: int, seed: int = 1) -> np.ndarray:
    """|mean (centroid - projection)| (px, u and v) of ``count`` 4 cm black squares put one at a time at
    seeded random table points (those next to the pusher's home skipped) and rendered."""
    cam = scene.cfg.camera
    model = scene.camera_model(cam)
    diffs = []
    for x, y in np.random.default_rng(seed).uniform(-0.25, 0.25, (count, 2)):
        if math.hypot(x + 0.22, y) < 0.08:  # the pusher stands at home
            continue
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[0.02, 0.02, 0.0005], rgbaColor=[0, 0, 0, 1],
                                  physicsClientId=scene.cid)
        body = p.createMultiBody(0, -1, vis, [x, y, 0.0005], physicsClientId=scene.cid)
        img = scene.render(cam)
        p.removeBody(body, physicsClientId=scene.cid)
        uv = project(model, (x, y, 0.001))
        u0, v0 = int(uv[0]), int(uv[1])
        vs, us = np.nonzero(img[v0 - 30:v0 + 30, u0 - 30:u0 + 30] < 40)
        diffs.append((us.mean() + u0 - 30 - uv[0], vs.mean() + v0 - 30 - uv[1]))
    return np.abs(np.mean(diffs, axis=0))
