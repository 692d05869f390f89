"""A tool held at the pusher tip, in the real PyBullet: parsed from text, it moves with the tip and
pushes the object earlier than the bare rod would (its face is ahead of the tip sphere)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pybullet as p
import pytest
from unopush.errors import SpecError
from unopush_sim import spec as specs
from unopush_sim.config import SceneConfig
from unopush_sim.scene import Scene
from unopush_sim.tool import parse_tool, tool_problem

H = SceneConfig().push_height_m


def test_tool_texts_parse():
    box = parse_tool("box:0.04x0.02x0.03")
    assert box.kind == "box" and box.size_m == (0.04, 0.02, 0.03) and box.offset_xy_m == (0.0, 0.0)
    cyl = parse_tool("cylinder:0.03x0.02@0.01,-0.005,0.5")
    assert cyl.size_m == (0.03, 0.03, 0.02) and cyl.offset_xy_m == (0.01, -0.005) and cyl.yaw_rad == 0.5
    assert tool_problem(box, H) is None and "clear the table" in tool_problem(parse_tool("box:0.04x0.02x0.05"), H)


@pytest.mark.parametrize("text", ["box:0.04x0.02", "sphere:0.02", "box:0.04x0.02x0.03@1,2", "box:0.5x0.02x0.03"])
def test_bad_tool_texts_are_spec_errors(text):
    with pytest.raises(SpecError):
        parse_tool(text)


def _tool_aabb(scene: Scene) -> np.ndarray:
    link = scene.rod_link if scene.cfg.arm else -1
    lo, hi = p.getAABB(scene.robot, link, physicsClientId=scene.cid)
    return np.array([lo, hi])


@pytest.mark.parametrize("arm", [False, True])
def test_the_tool_moves_with_the_tip(arm):
    scene = Scene(replace(SceneConfig(), arm=arm, tool=parse_tool("box:0.04x0.02x0.03")))
    try:
        for target in ([0.0, 0.0, H], [0.05, 0.08, H]):
            scene.reset_arm(np.array(target))  # the arm's joints solved for the target (a no-op without arm)
            scene.set_tip_target(np.array(target))
            scene._tip_prev = np.array(target)
            scene.step()
            lo, hi = _tool_aabb(scene)
            tip = scene.tip_state()[0]
            assert np.allclose(tip[:2], target[:2], atol=1e-4)
            # the box's x extent (0.04) and y extent (0.02) around the tip (Bullet pads AABBs a little)
            assert abs(lo[0] - (tip[0] - 0.02)) < 0.002 and abs(hi[0] - (tip[0] + 0.02)) < 0.002
            assert abs(lo[1] - (tip[1] - 0.01)) < 0.002 and abs(hi[1] - (tip[1] + 0.01)) < 0.002
            assert lo[2] > 0.0, "the tool clears the table"
    finally:
        scene.close()


def _push_x_by(tool_text: str | None, arm: bool) -> float:
    """X at the origin, the tip from x = -0.09 pushed 0.04 m along +x: how far X moved."""
    cfg = replace(SceneConfig(), arm=arm, tool=parse_tool(tool_text) if tool_text else None)
    scene = Scene(cfg)
    try:
        scene.load_object(specs.load_builtin("X"), (0.0, 0.0, 0.0))
        first = np.array([-0.09, 0.0, H])
        scene.reset_arm(first)
        scene.set_tip_target(first)
        scene._tip_prev = first.copy()
        scene.step()
        for k in range(1, int(0.8 / scene.dt) + 1):
            scene.set_tip_target(first + [0.05 * k * scene.dt, 0.0, 0.0])
            scene.step()
        return scene.object_state().x
    finally:
        scene.close()


@pytest.mark.parametrize("arm", [False, True])
def test_the_tool_pushes_the_object_from_its_face(arm):
    bare, tool = _push_x_by(None, arm), _push_x_by("box:0.04x0.02x0.03", arm)
    # the tip ends at x = -0.05: the bare rod (radius 0.01) reaches X's back (-0.05) at -0.06 and pushes
    # it ~1 cm; the tool's face (0.02 ahead of the tip) touches it at -0.07 and pushes it ~1 cm further
    assert 0.005 < bare < 0.015 and 0.015 < tool < 0.025 and tool - bare > 0.008, (bare, tool)
