"""Near the workspace edge the executor starts its approach inside the workspace, keeps every pusher
target inside, and never waits forever for a start point it cannot reach."""

from __future__ import annotations

import math

import numpy as np
from unopush.core.execution import ExecutionConfig, PushExecutor, _enter_workspace
from unopush.core.synthetic import CYLINDER_X, SyntheticPushWorld
from unopush.core.workspace import EXECUTION_MARGIN_M, Workspace

WORKSPACE = Workspace.rectangle((-0.22, 0.18), (-0.30, 0.30))


def test_enter_workspace_slides_along_the_push_line():
    cfg = ExecutionConfig(workspace=WORKSPACE, workspace_margin_m=0.0)
    p = _enter_workspace(cfg, np.array([0.25, 0.0]), np.array([-1.0, 0.0]), 0.2)
    assert math.isclose(p[0], 0.18) and p[1] == 0.0
    inside = np.array([0.0, 0.0])
    assert _enter_workspace(cfg, inside, np.array([1.0, 0.0]), 0.2) is inside


def test_push_at_the_edge_stays_inside_and_touches():
    cfg = ExecutionConfig(workspace=WORKSPACE)
    world = SyntheticPushWorld(CYLINDER_X, pose_xyt=(0.12, 0.0, 0.0), pusher_xy=(0.0, -0.1),
                               rng=np.random.default_rng(0))
    ex = PushExecutor(cfg)
    u = np.array([0.0, 0.0])  # P on the +x side: 0.12 m beyond the object, outside the workspace
    ex.start(u, world.pose, world.pusher)
    outcome = None
    for _ in range(400):
        step = ex.tick(world.pose, world.pusher)
        if step.finished is not None:
            outcome = step.finished
            break
        (x0, x1), (y0, y1) = WORKSPACE.bounds
        assert np.all(step.path[:, 0] >= x0) and np.all(step.path[:, 0] <= x1)
        assert np.all(step.path[:, 1] >= y0) and np.all(step.path[:, 1] <= y1)
        world.step(step.path, step.speed_mps, cfg.tick_s)
    assert outcome is not None and outcome.touched
    assert outcome.motion[0] < 0  # pushed from the +x side toward −x in the body frame


def test_targets_keep_the_execution_margin_inside():
    cfg = ExecutionConfig(workspace=WORKSPACE)
    assert cfg.allowed_workspace == WORKSPACE.inset(EXECUTION_MARGIN_M)
    assert cfg.allowed_workspace.bounds == ((-0.22 + 0.003, 0.18 - 0.003), (-0.30 + 0.003, 0.30 - 0.003))
    assert ExecutionConfig().allowed_workspace is None


# a hexagon whose right edge cuts through where the +x approach of the object at (0.12, 0) would start
HEXAGON = Workspace.polygon([(0.18, -0.1), (0.18, 0.1), (0.05, 0.3), (-0.22, 0.3), (-0.22, -0.3), (0.05, -0.3)])


def test_enter_a_polygon_workspace_along_the_push_line():
    cfg = ExecutionConfig(workspace=HEXAGON, workspace_margin_m=0.0)
    p = _enter_workspace(cfg, np.array([0.25, 0.0]), np.array([-1.0, 0.0]), 0.2)
    assert np.allclose(p, [0.18, 0.0])
    p = _enter_workspace(cfg, np.array([0.2, 0.3]), np.array([-1.0, 0.0]), 0.5)  # along the top edge: at its end
    assert np.allclose(p, [0.05, 0.3]) and HEXAGON.contains(*p)


def test_push_at_a_polygon_edge_stays_inside_and_touches():
    cfg = ExecutionConfig(workspace=HEXAGON)
    world = SyntheticPushWorld(CYLINDER_X, pose_xyt=(0.08, 0.0, 0.0), pusher_xy=(-0.05, -0.1),
                               rng=np.random.default_rng(0))
    ex = PushExecutor(cfg)
    ex.start(np.array([0.0, 0.0]), world.pose, world.pusher)
    outcome = None
    for _ in range(400):
        step = ex.tick(world.pose, world.pusher)
        if step.finished is not None:
            outcome = step.finished
            break
        assert HEXAGON.contains_points(step.path).all()
        world.step(step.path, step.speed_mps, cfg.tick_s)
    assert outcome is not None and outcome.touched and outcome.motion[0] < 0
