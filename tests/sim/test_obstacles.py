"""Loose obstacles in the real PyBullet: parsed from text, moved when the object is pushed into them,
at rest otherwise, put back by a reset; and the scene without obstacles is the scene of before."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from unopush.errors import SpecError
from unopush_sim import spec as specs
from unopush_sim.config import SceneConfig
from unopush_sim.obstacle_spec import obstacle_text, parse_obstacle
from unopush_sim.scene import Scene

H = SceneConfig().push_height_m


def _push_x(scene: Scene, start_x: float, distance_m: float, speed_mps: float = 0.05) -> None:
    """The free pusher from (start_x, 0) along +x at push height, then a short rest."""
    first = np.array([start_x, 0.0, H])
    scene.set_tip_target(first)
    scene._tip_prev = first.copy()
    n = int(distance_m / speed_mps / scene.dt)
    for k in range(1, n + 1):
        scene.set_tip_target(first + [speed_mps * k * scene.dt, 0.0, 0.0])
        scene.step()
    for _ in range(int(0.3 / scene.dt)):
        scene.step()


def _scene(*obstacles: str, arm: bool = False) -> Scene:
    return Scene(replace(SceneConfig(), arm=arm, obstacles=tuple(parse_obstacle(o) for o in obstacles)))


def test_obstacle_texts_parse_into_specs_and_poses():
    box = parse_obstacle("box:0.04x0.03x0.05:0.2@0.1,-0.05,0.3")
    assert box.pose == (0.1, -0.05, 0.3) and box.spec.mass_kg == 0.2
    assert box.spec.parts[0].size_m == (0.04, 0.03, 0.05) and abs(sum(box.spec.support_w) - 1) < 1e-9
    cyl = parse_obstacle("cylinder:0.04x0.05@0,0,0")
    assert cyl.spec.parts[0].kind == "cylinder" and cyl.spec.mass_kg == 0.1
    assert parse_obstacle("X@0.1,0.1,0").spec.name == "X"
    text = obstacle_text("box", (0.04, 0.04, 0.04), 0.1, (0.12345, -0.1, 0.0))
    assert text == "box:0.04x0.04x0.04:0.1@0.1235,-0.1000,0.0000" and parse_obstacle(text).pose[0] == 0.1235


@pytest.mark.parametrize("text", ["box:0.04x0.04@0,0,0", "box:0.04x0.04x0.04@0,0", "cylinder:0.04x0.05",
                                  "box:0.04x0.04x0.04:9@0,0,0", "box:0.001x0.04x0.04@0,0,0", "nothing@0,0,0"])
def test_bad_obstacle_texts_are_spec_errors(text):
    with pytest.raises(SpecError):
        parse_obstacle(text)


def test_the_object_pushed_into_an_obstacle_moves_it_and_the_contact_is_noted():
    scene = _scene("box:0.04x0.04x0.04:0.1@0.12,0,0", "cylinder:0.04x0.04:0.1@0.0,0.2,0")
    try:
        scene.load_object(specs.load_builtin("X"), (0.0, 0.0, 0.0))  # a disc of radius 0.05
        scene.obstacles.reset()
        _push_x(scene, -0.065, 0.12)
        ahead, aside = scene.obstacles.summary()
        assert ahead["moved_m"] > 0.03, ahead            # X's front went from 0.05 to ~0.17: the box moved
        assert ahead["first_contact_s"] is not None and 0.5 < ahead["first_contact_s"] < 2.4
        assert aside["moved_m"] < 1e-4 and aside["first_contact_s"] is None, "the other one stays at rest"
        scene.obstacles.reset()
        back = scene.obstacles.summary()[0]
        assert back["moved_m"] == 0.0 and back["first_contact_s"] is None
    finally:
        scene.close()


def test_an_obstacle_slides_to_a_stop_by_its_table_friction():
    import pybullet as p
    scene = _scene("box:0.04x0.04x0.04:0.1@0.1,0.1,0")
    try:
        body = scene.obstacles.bodies[0].body
        p.resetBaseVelocity(body, [0.2, 0, 0], [0, 0, 0], physicsClientId=scene.cid)
        for _ in range(int(0.5 / scene.dt)):
            scene.step()
        x = scene.obstacles.summary()[0]["pose"][0]
        # mu g = 3.92 m/s^2: from 0.2 m/s it stops after 0.2^2 / (2 mu g) = 5.1 mm
        assert 0.1 + 0.004 < x < 0.1 + 0.0065
        assert math.hypot(*p.getBaseVelocity(body, physicsClientId=scene.cid)[0][:2]) < 1e-6
    finally:
        scene.close()


def test_the_same_push_without_obstacles_is_bit_for_bit_the_scene_of_before():
    runs = []
    for cfg in (SceneConfig(arm=False), replace(SceneConfig(), arm=False, obstacles=())):
        scene = Scene(cfg)
        try:
            assert scene.obstacles is None
            scene.load_object(specs.load_builtin("A"), (0.0, 0.0, 0.0))
            _push_x(scene, -0.095, 0.05)
            st = scene.object_state()
            runs.append((st.x, st.y, st.theta))
        finally:
            scene.close()
    assert runs[0] == runs[1] and runs[0][0] > 0.02


def test_the_command_line_puts_obstacles_and_a_tool_into_the_scene_config():
    from unopush_sim.cli import config_from_args, serve_parser

    a = serve_parser().parse_args(["--obstacle", "box:0.04x0.04x0.04@0.1,0,0",
                                   "--obstacle", "cylinder:0.03x0.04@0,0.2,0", "--tool", "box:0.04x0.02x0.03"])
    scene = config_from_args(a).scene
    assert [o.pose for o in scene.obstacles] == [(0.1, 0.0, 0.0), (0.0, 0.2, 0.0)]
    assert scene.tool.size_m == (0.04, 0.02, 0.03)
    plain = config_from_args(serve_parser().parse_args([])).scene
    assert plain.obstacles == () and plain.tool is None and plain == SceneConfig()
