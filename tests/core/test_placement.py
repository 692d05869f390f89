"""anchor "auto": a reference is turned about the object to keep the largest margin (capped) to the
workspace edge; only one that fits at no turn is also shifted (largest margin, shortest shift) and, when
closed, re-started at its waypoint nearest the object."""

from __future__ import annotations

import numpy as np
import pytest
from unopush.core import trajectories
from unopush.core.placement import (
    best_turn,
    fit_shift,
    is_closed,
    margin,
    place_inside,
    restart_nearest,
    turned_about,
)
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


def test_turning_about_the_object_keeps_its_start_there():
    ref = _circle_at_study_pose()
    turned = turned_about(ref, STUDY_POSE[:2], np.pi / 2)
    assert np.allclose(turned.points[0], [-0.02, -0.15, np.pi / 2])
    assert np.allclose(turned.points[:, :2].mean(axis=0), [-0.17, -0.15], atol=1e-3)  # centre now to the -x


def test_auto_turns_the_study_circle_away_from_the_nearer_edge():
    ref = _circle_at_study_pose()
    placed = place_inside(ref, REACH, STUDY_POSE[:2])
    assert np.allclose(placed.points[0, :2], STUDY_POSE[:2])  # still starts exactly at the object
    assert margin(placed.points[:, :2], REACH) > margin(ref.points[:, :2], REACH) + 0.03  # 5 -> 8.4 cm
    shifted = margin(ref.points[:, :2] + fit_shift(ref.points, REACH), REACH)
    assert margin(placed.points[:, :2], REACH) > shifted - 0.002  # about as much room as the best shift
    # on the rectangle no turn helps (the circle is 0.3 m across in any heading): unchanged
    assert np.array_equal(place_inside(ref, RECT, STUDY_POSE[:2]).points, ref.points)


def test_the_nearest_turn_with_the_wanted_margin_is_taken():
    small = trajectories.anchor_at(trajectories.circle(0.03), np.array([0.10, 0.0, 0.0]))  # 2 cm from +x at 0
    turned, m = best_turn(small, RECT, np.array([0.10, 0.0]), want_margin_m=0.05)
    assert m >= 0.05
    heading = turned.points[0, 2]
    assert 0.0 < heading < np.pi / 2 + 0.02  # turned counter-clockwise just far enough, not all the way round


def test_a_reference_that_fits_at_no_turn_is_shifted_and_restarted():
    # near the +x, +y corner every circle through the object leaves the rectangle (its centre would have
    # to be 0.15 m from all edges, 0.156 m from the object at best)
    pose = np.array([0.15, 0.25, 0.0])
    ref = trajectories.anchor_at(trajectories.circle(0.15), pose)
    assert best_turn(ref, RECT, pose[:2])[1] < 0.0
    placed = place_inside(ref, RECT, pose[:2])
    assert margin(placed.points[:, :2], RECT) == pytest.approx(0.05, abs=1e-3)  # the 0.4 m x side's room
    gaps = np.hypot(*(placed.points[:, :2] - pose[:2]).T)
    assert is_closed(placed) and gaps[0] == pytest.approx(gaps.min())  # re-started at the nearest waypoint
