"""The goal check against the endpoint's workspace: the exact reason texts, the boundary allowed."""

from __future__ import annotations

import time

import numpy as np
import pytest
from unopush.core import trajectories
from unopush.core.trajectories import MAX_REFERENCE_LENGTH_M, TrajectoryError
from unopush.core.workspace import Workspace
from unopush.protocol import Goal
from unopush.service.references import build_reference, outside_workspace

RECT = Workspace.rectangle((-0.22, 0.18), (-0.30, 0.30))


def waypoints(*xy) -> trajectories.Reference:
    return trajectories.Reference(np.array(xy, dtype=float), trajectories.SPACING_M)


def test_a_reference_inside_or_on_the_edge_passes():
    assert outside_workspace(waypoints((-0.22, 0.0), (0.18, 0.3)), RECT, margin_m=0.0) is None
    assert outside_workspace(waypoints((5.0, 5.0), (6.0, 6.0)), None, margin_m=0.0) is None


def test_the_reason_names_the_axis_the_span_and_the_allowed_interval():
    ref = waypoints((-0.1, 0.0), (0.25, 0.1))
    assert outside_workspace(ref, RECT, margin_m=0.0) == (
        "reference leaves the workspace on x: spans [-0.100, 0.250] m, allowed [-0.220, 0.180] m")
    assert outside_workspace(waypoints((0.0, -0.1), (0.0, 0.295)), RECT, margin_m=0.01) == (
        "reference leaves the workspace on y: spans [-0.100, 0.295] m, allowed [-0.290, 0.290] m")


def test_a_polygon_workspace_is_checked_beyond_its_bounds():
    tri = Workspace.polygon([(0.0, 0.0), (0.2, 0.0), (0.0, 0.2)])
    assert outside_workspace(waypoints((0.05, 0.05), (0.1, 0.1)), tri, margin_m=0.0) is None
    assert outside_workspace(waypoints((0.05, 0.05), (0.15, 0.1)), tri, margin_m=0.0) == (
        "reference leaves the workspace: waypoint (0.150, 0.100) m is outside the allowed polygon")


def waypoint_goal(points) -> Goal:
    return Goal.model_validate({"schema": 1, "goal_id": "w1", "reference": {"kind": "waypoints", "points": points}})


@pytest.mark.parametrize("points, needle", [
    ([[0, 0], [1e12, 0]], "beyond the limit"),
    ([[0, 0], [10_000, 0]], "beyond the limit"),
    ([[0, 0], [9, 0], [-9, 0]], "above the limit"),
])
def test_hostile_waypoints_are_refused_at_once(points, needle):
    t0 = time.perf_counter()
    with pytest.raises(TrajectoryError, match=needle):
        build_reference(waypoint_goal(points), np.zeros(3))
    assert time.perf_counter() - t0 < 0.1


def test_the_longest_allowed_waypoint_goal_is_built_quickly():
    side = MAX_REFERENCE_LENGTH_M / 4 - 1e-9  # a square of 20 m perimeter
    points = [[0, 0], [side, 0], [side, side], [0, side], [0, 0]]
    t0 = time.perf_counter()
    ref = build_reference(waypoint_goal(points), np.zeros(3))
    assert time.perf_counter() - t0 < 1.0
    assert len(ref) == int(MAX_REFERENCE_LENGTH_M / trajectories.SPACING_M) + 1


def test_anchor_auto_moves_a_circle_away_from_the_nearer_edge():
    from unopush.protocol import Goal
    from unopush.service.references import build_reference

    reach = Workspace.polygon([(-0.22, -0.30), (0.19, -0.30), (0.23, -0.20), (0.25, -0.10),
                               (0.25, 0.10), (0.23, 0.20), (0.19, 0.30), (-0.22, 0.30)])
    pose = np.array([-0.02, -0.15, 0.0])
    spec = {"schema": 1, "goal_id": "a", "reference": {"kind": "circle", "radius_m": 0.15}}
    anchored = build_reference(Goal(**spec), pose, reach)
    auto = build_reference(Goal(**spec, anchor="auto"), pose, reach)
    assert np.allclose(anchored.points[:, 0].min(), -0.17, atol=1e-3)  # 5 cm from the -x edge
    assert auto.points[:, 0].min() > -0.14 and auto.points[:, 0].max() < 0.17  # 8.4 cm from both x edges
    assert np.allclose(auto.points[0, :2], pose[:2])  # still starts at the object
    assert outside_workspace(auto, reach, margin_m=0.0) is None
    # no workspace known: auto is object
    assert np.array_equal(build_reference(Goal(**spec, anchor="auto"), pose, None).points, anchored.points)


def anchored_goal(points, anchor) -> Goal:
    return Goal.model_validate({"schema": 1, "goal_id": "g1", "anchor": anchor,
                                "reference": {"kind": "waypoints", "points": points}})


OBJECT_POSE = np.array([0.05, -0.1, np.pi / 2])
EAST = [[0.0, 0.0], [0.02, 0.0]]


def test_anchor_object_moves_and_turns_the_path_along_the_object_heading():
    ref = build_reference(anchored_goal(EAST, "object"), OBJECT_POSE)
    np.testing.assert_allclose(ref.points[0], OBJECT_POSE, atol=1e-12)
    np.testing.assert_allclose(ref.points[-1, :2], [0.05, -0.08], atol=1e-12)  # east turned to north


def test_anchor_object_position_only_moves_the_path():
    ref = build_reference(anchored_goal(EAST, "object_position"), OBJECT_POSE)
    np.testing.assert_allclose(ref.points[0, :2], OBJECT_POSE[:2], atol=1e-12)
    np.testing.assert_allclose(ref.points[-1], [0.07, -0.1, 0.0], atol=1e-12)  # still east, heading 0


def test_a_theta_column_is_kept_and_turned_with_the_path():
    ref = build_reference(anchored_goal([[0.0, 0.0, 0.3], [0.02, 0.0, 0.5]], "table"), OBJECT_POSE)
    assert ref.points[0, 2] == pytest.approx(0.3) and ref.points[-1, 2] == pytest.approx(0.5)
    assert np.all(np.diff(ref.points[:, 2]) > 0)  # turned along the segment, not the path's heading 0
    turned = build_reference(anchored_goal([[0.0, 0.0, 0.3], [0.02, 0.0, 0.5]], "object"), OBJECT_POSE)
    assert turned.points[0, 2] == pytest.approx(np.pi / 2) and turned.points[-1, 2] == pytest.approx(np.pi / 2 + 0.2)


def test_a_theta_on_some_waypoints_only_is_refused():
    with pytest.raises(TrajectoryError, match="1 of 2 waypoints have a theta"):
        build_reference(anchored_goal([[0.0, 0.0, 0.3], [0.02, 0.0]], "table"), OBJECT_POSE)
