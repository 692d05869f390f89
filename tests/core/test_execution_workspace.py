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


# the sim's default workspace: the polygon of the simulated Panda's reach (unopush_sim.config)
REACH = Workspace.polygon([(-0.22, -0.30), (0.19, -0.30), (0.23, -0.20), (0.25, -0.10),
                           (0.25, 0.10), (0.23, 0.20), (0.19, 0.30), (-0.22, 0.30)])


def test_controls_all_round_an_object_at_the_reach_polygons_slanted_edge():
    """Eight controls all round a disc near the slanted +x/+y edge: every one touches, every target stays
    inside the polygon (less the execution margin) and no reposition moves the object."""
    from unopush.core.synthetic import CYLINDER_X

    cfg = ExecutionConfig(workspace=REACH)
    world = SyntheticPushWorld(CYLINDER_X, pose_xyt=(0.15, 0.2, 0.0), pusher_xy=(0.0, 0.1),
                               rng=np.random.default_rng(0))
    ex = PushExecutor(cfg)
    for a in np.linspace(0.0, 2 * np.pi, 9)[:-1]:
        ex.start(np.array([a, 0.0]), world.pose, world.pusher)
        for _ in range(600):
            step = ex.tick(world.pose, world.pusher)
            if step.finished is not None:
                break
            assert cfg.allowed_workspace.contains_points(step.path).all(), (a, step.path)
            before = world.pose.copy()
            world.step(step.path, step.speed_mps, cfg.tick_s)
            if step.phase == "reposition":
                assert np.hypot(*(world.pose[:2] - before[:2])) == 0.0, a
        assert step.finished is not None and step.finished.touched, a


def test_pull_in_moves_outside_points_radially_into_the_polygon():
    ex = PushExecutor(ExecutionConfig(workspace=REACH))
    pose = np.array([0.15, 0.2, 0.0])
    q = np.array([0.27, 0.25])  # beyond the slanted edge
    p = ex._pull_in(pose, q, 0.05)
    assert ex.cfg.allowed_workspace.contains(*p)
    v, w = q - pose[:2], p - pose[:2]
    assert abs(v[0] * w[1] - v[1] * w[0]) < 1e-12 and 0.05 <= np.hypot(*w) < np.hypot(*v)  # same ray, nearer


def test_an_approach_that_cannot_advance_ends_as_a_miss():
    """The pusher held still (its line clamped at the edge): the control ends after max_line_ticks."""
    cfg = ExecutionConfig(max_line_ticks=30)
    ex = PushExecutor(cfg)
    pose, pusher = np.array([0.0, 0.0, 0.0]), np.array([0.12, 0.0])
    ex.start(np.array([0.0, 0.0]), pose, pusher)
    steps = [ex.tick(pose, pusher) for _ in range(32)]
    finished = [k for k, step in enumerate(steps) if step.finished is not None]
    assert finished == [30] and not steps[30].finished.touched  # the line began at tick 0 (at P already)


def test_abandon_and_forget_contacts():
    ex = PushExecutor(ExecutionConfig())
    ex.contact_radius_max = 0.05
    assert ex.clear_radius() == 0.08
    ex.start(np.array([0.0, 0.0]), np.zeros(3), np.array([0.0, -0.1]))
    assert ex.busy
    ex.abandon()
    assert not ex.busy and ex.tick(np.zeros(3), np.zeros(2)).finished is None
    ex.forget_contacts()
    assert ex.clear_radius() == ex.cfg.virtual_radius_m


def test_a_reposition_that_moves_the_object_learns_the_contact_and_goes_round_it():
    pose = np.zeros(3)
    for learn in (True, False):
        ex = PushExecutor(ExecutionConfig(hull_hop=False, reposition_learns_touch=learn))
        ex.contact_radius_max = 0.05  # seen so far: the clearance circle is 0.08 m
        assert not ex.start(np.array([math.pi / 2, 0.0]), pose, np.array([0.08, 0.0]))
        assert ex.tick(pose, np.array([0.08, 0.0])).phase == "reposition"
        touched = pose + np.array([0.0, -0.002, 0.0])  # an arm beyond that circle: the object moved 2 mm
        pusher = np.array([0.06, 0.06])  # 0.085 m from the object, inside the next arc
        ex.tick(pose, pusher)  # the tick before, already there: the swept segment is this one point
        step = ex.tick(touched, pusher)
        assert step.phase == "reposition"
        if learn:
            assert math.isclose(ex.contact_radius_max, math.hypot(0.06, 0.062))
            assert math.isclose(ex.clear_radius(), min(ex.cfg.virtual_radius_m, ex.contact_radius_max + 0.03))
            assert ex.reposition_radius() == ex.clear_radius()  # the grown circle clears it: no wider arc
            assert np.hypot(*(step.path[0] - touched[:2])) > np.hypot(*(pusher - touched[:2]))  # out first
        else:
            assert ex.contact_radius_max == 0.05


def test_a_reposition_touch_beyond_the_virtual_circle_widens_the_arc():
    """A part that reaches past R (a T-shape's corner): the arc at the pusher's own radius dragged it
    round, so after that touch the route goes out to clearance_m beyond it first, and stays out."""
    pose = np.zeros(3)
    ex = PushExecutor(ExecutionConfig(hull_hop=False))
    ex.contact_radius_max = 0.09  # the clearance circle is R = 0.12 m
    assert ex.reposition_radius() == ex.clear_radius() == ex.cfg.virtual_radius_m
    assert not ex.start(np.array([math.pi / 2, 0.0]), pose, np.array([0.125, 0.0]))
    assert ex.tick(pose, np.array([0.125, 0.0])).phase == "reposition"
    touched = pose + np.array([0.0, 0.002, 0.0])  # the object moved 2 mm: the pusher, 0.125 m out, touched
    pusher = np.array([0.125, 0.0])
    step = ex.tick(touched, pusher)
    r_touch = math.hypot(0.125, -0.002)
    assert math.isclose(ex.reposition_radius(), r_touch + ex.cfg.clearance_m)
    assert ex.clear_radius() == ex.cfg.virtual_radius_m  # the clearance circle stays; line starts move out
    out = np.hypot(*(step.path[-1] - touched[:2])) - np.hypot(*(pusher - touched[:2]))
    assert out > 0.8 * ex.cfg.travel_speed_mps * ex.cfg.tick_s  # radially out, not along the 0.125 m arc
    ex.abandon()
    assert not ex.start(np.array([-math.pi / 2, 0.0]), touched, pusher)  # the next control: still the wide arc
    assert math.isclose(ex.reposition_radius(), r_touch + ex.cfg.clearance_m)
    ex.forget_contacts()
    assert ex.reposition_radius() == ex.cfg.virtual_radius_m


def test_after_a_far_touch_lines_start_on_the_wider_circle_and_are_reached():
    """A line start on the clearance circle could lie on the part touched beyond it: the approach to it
    dragged a random T-shape 20 mm in 200 ticks. After such a touch lines start on the reposition
    circle, the approach may run that much longer, and a pusher following the paths gets there."""
    pose = np.zeros(3)
    ex = PushExecutor(ExecutionConfig(hull_hop=False))
    ex.contact_radius_max = 0.09  # the clearance circle is R = 0.12 m
    ex.touch_radius_max = 0.12  # the reposition circle 0.15 m
    pusher = np.array([0.15, 0.0])
    assert not ex.start(np.array([math.pi / 2, 0.0]), pose, pusher)
    phases = []
    for _ in range(60):
        step = ex.tick(pose, pusher)
        phases.append(step.phase)
        if step.phase != "reposition":
            break
        pusher = step.path[-1]  # a pusher that follows every path to its end
    assert phases[-1] == "approach", phases
    assert np.allclose(ex.line_start, [0.0, ex.reposition_radius()])  # the radial line u = (pi/2, 0)
    assert math.isclose(ex.approach_limit_m, ex.cfg.max_approach_m + ex.reposition_radius() - ex.clear_radius())
    ex.forget_contacts()
    ex.contact_radius_max = 0.09
    assert not ex.start(np.array([math.pi / 2, 0.0]), pose, pusher)
    assert np.allclose(ex._line_start(), [0.0, ex.cfg.virtual_radius_m])  # without the touch: on R


def test_a_reposition_pusher_on_the_last_leg_goes_straight_to_the_line_start():
    """A line start inside the reposition circle (moved in along its line at the workspace edge): the
    route's last leg runs in from the arc's end, and a pusher on it goes on, not radially out again
    every other tick until the reposition ran out of its ticks."""
    pose = np.zeros(3)
    ex = PushExecutor(ExecutionConfig(hull_hop=False))
    assert not ex.start(np.array([math.pi / 2, 0.0]), pose, np.array([0.12, 0.0]))
    goal = np.array([0.0, 0.09])  # 30 mm inside R = 0.12 m
    on_leg = np.array([0.001, 0.105])
    route = ex._reposition_route(pose, on_leg, goal)
    assert len(route) == 1 and np.allclose(route[0], goal)
    beside = np.array([0.03, 0.1])  # inside R, off the leg: out to the circle, round, and in
    route = ex._reposition_route(pose, beside, goal)
    assert len(route) > 2 and math.isclose(np.hypot(*route[0]), ex.cfg.virtual_radius_m)
