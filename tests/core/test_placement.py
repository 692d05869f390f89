"""anchor "auto": a reference is moved to where it keeps the largest margin (capped) to the workspace
edge by the shortest shift, and a closed one re-starts at its waypoint nearest the object."""

from __future__ import annotations

import numpy as np
import pytest
from unopush.core import trajectories
from unopush.core.placement import fit_shift, is_closed, margin, place_inside, restart_nearest
from unopush.core.workspace import Workspace

RECT = Workspace.rectangle((-0.22, 0.18), (-0.30, 0.30))
REACH = Workspace.polygon([(-0.22, -0.30), (0.19, -0.30), (0.23, -0.20), (0.25, -0.10),
                           (0.25, 0.10), (0.23, 0.20), (0.19, 0.30), (-0.22, 0.30)])
STUDY_POSE = np.array([-0.02, -0.15, 0.0])  # the study's start: the anchored circle's centre at (-0.02, 0)


def _circle_at_study_pose() -> trajectories.Reference:
    return trajectories.anchor_at(trajectories.circle(0.15), STUDY_POSE)


def test_margin_is_the_distance_to_the_nearest_edge():
    assert margin(np.array([[0.0, 0.0]]), RECT) == pytest.approx(0.18)
    assert margin(np.array([[0.0, 0.0], [0.3, 0.0]]), RECT) == pytest.approx(-0.12)


def test_a_circle_is_centred_on_the_binding_axis_and_left_alone_on_the_other():
    ref = _circle_at_study_pose()
    t = fit_shift(ref.points, RECT)
    # x: 0.3 m of circle in 0.4 m of rectangle -> 5 cm each side (centre x = -0.02 already); y: 0.15 m > 5 cm
    assert np.allclose(t, [0.0, 0.0], atol=1e-6)
    t = fit_shift(ref.points, REACH)
    moved = ref.points[:, :2] + t
    assert margin(moved, REACH) == pytest.approx(max(margin(ref.points[:, :2] + [dx, 0.0], REACH)
                                                     for dx in np.linspace(0.0, 0.06, 601)), abs=2e-4)
    assert t[0] > 0.02 and abs(t[1]) < 1e-6  # toward the reach's wider +x side; y untouched
    assert margin(moved, REACH) > margin(ref.points[:, :2], REACH) + 0.01


def test_the_shift_stops_at_the_wanted_margin():
    small = trajectories.anchor_at(trajectories.circle(0.03), np.array([0.10, 0.0, 0.0]))  # 8 cm from +x at x=0.16
    t = fit_shift(small.points, RECT, want_margin_m=0.05)
    assert margin(small.points[:, :2] + t, RECT) == pytest.approx(0.05, abs=1e-6)
    assert np.hypot(*t) == pytest.approx(0.05 - margin(small.points[:, :2], RECT), abs=1e-6)
    roomy = trajectories.anchor_at(trajectories.circle(0.03), np.array([-0.02, -0.03, 0.0]))
    assert np.allclose(fit_shift(roomy.points, RECT, want_margin_m=0.05), 0.0, atol=1e-6)


def test_closed_references_restart_at_the_waypoint_nearest_the_object():
    ref = _circle_at_study_pose()
    assert is_closed(ref) and is_closed(trajectories.square(0.2)) and not is_closed(trajectories.letter("C"))
    top = restart_nearest(ref, np.array([-0.02, 0.16]))
    assert np.allclose(top.points[0, :2], [-0.02, 0.15], atol=0.003)
    assert np.allclose(top.points[-1, :2], top.points[0, :2])
    assert len(top) == len(ref) and top.length_m == pytest.approx(ref.length_m)
    # same direction (counter-clockwise): at the top the circle heads -x
    assert top.points[1, 0] < top.points[0, 0]
    letter = trajectories.letter("C")
    assert restart_nearest(letter, np.array([1.0, 1.0])) is letter


def test_place_inside_keeps_the_object_on_the_reference():
    ref = place_inside(_circle_at_study_pose(), REACH, STUDY_POSE[:2])
    assert margin(ref.points[:, :2], REACH) > 0.08
    assert np.hypot(*(ref.points[0, :2] - STUDY_POSE[:2])) < 0.01
