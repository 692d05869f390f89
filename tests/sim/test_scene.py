"""Contact of the pusher with objects made of several parts, in the real PyBullet."""

from __future__ import annotations

import math

import numpy as np
import pytest
from unopush_sim import spec as specs
from unopush_sim.config import SceneConfig
from unopush_sim.physics_check import body_frame_push
from unopush_sim.scene import Scene

CYLINDER = {"kind": "cylinder", "size_m": [0.1, 0.05], "offset_m": [0, 0, 0.025]}
BOX_BESIDE = {"kind": "box", "size_m": [0.06, 0.08, 0.05], "offset_m": [0, 0.08, 0.025]}  # y from 0.04 to 0.12
BOX_LINE_Y = 0.09  # a push along x on this line meets the box and passes the disc (radius 0.05) by 3 cm


def _spec(parts, com_y):
    return specs.parse_spec({"name": "box_and_cylinder", "parts": parts, "mass_kg": 0.3,
                             "com_offset_m": [0.0, com_y, 0.025], "tag": {"id": 5, "size_m": 0.05}})


def _moved(push):
    dx, dy, dth = push
    return math.hypot(dx, dy), abs(dth)


def test_a_box_part_beside_a_cylinder_is_pushed():
    both = _spec([CYLINDER, BOX_BESIDE], com_y=0.03)
    bare = _spec([CYLINDER], com_y=0.0)
    dist, turn = _moved(body_frame_push(both, 0.0, offset_y_m=BOX_LINE_Y))
    assert dist > 0.005 and turn > 0.2, "pushing the box part moves and turns the object"
    dist, turn = _moved(body_frame_push(bare, 0.0, offset_y_m=BOX_LINE_Y))
    assert dist < 1e-6 and turn < 1e-6, "the same push passes the bare cylinder"


def test_the_cylinder_part_is_still_pushed_through_its_sphere_proxy():
    both = _spec([CYLINDER, BOX_BESIDE], com_y=0.03)
    dx, _, _ = body_frame_push(both, 0.0, offset_y_m=0.0)
    assert dx > 0.05


@pytest.mark.parametrize("arm", [False, True])
def test_one_proxy_link_per_part_only_when_a_part_is_a_cylinder(arm):
    import pybullet as p
    scene = Scene(SceneConfig(arm=arm))
    try:
        scene.load_object(_spec([CYLINDER, BOX_BESIDE], com_y=0.03), (0.0, 0.0, 0.0))
        assert p.getNumJoints(scene.body, physicsClientId=scene.cid) == 2
        scene.load_object(specs.load_builtin("C"), (0.0, 0.0, 0.0))  # boxes only: the base touches the pusher
        assert p.getNumJoints(scene.body, physicsClientId=scene.cid) == 0
        for _ in range(24):
            scene.step()
        assert abs(scene.object_state().x) < 1e-6
    finally:
        scene.close()


def test_the_box_and_cylinder_push_is_invariant_to_world_yaw():
    both = _spec([CYLINDER, BOX_BESIDE], com_y=0.03)
    runs = np.array([body_frame_push(both, math.radians(y), offset_y_m=BOX_LINE_Y) for y in (0, 30, 75)])
    assert np.ptp(runs[:, :2], axis=0).max() < 1e-4 and np.ptp(runs[:, 2]) < math.radians(0.1)
