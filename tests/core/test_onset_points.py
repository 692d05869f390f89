"""Onset points and the fast approach onto a concave face (pure, no I/O)."""

import math
from dataclasses import replace

import numpy as np
from unopush.core.execution import ONSET_DEEPER_M, ExecutionConfig, PushExecutor
from unopush.core.onset_points import OnsetPoints


def test_first_along_takes_the_nearest_point_close_to_the_ray_and_ahead_of_it():
    pts = OnsetPoints()
    for p in [(0.05, 0.0), (0.03, 0.002), (0.02, 0.01), (-0.01, 0.0)]:
        pts.add(p)
    pts.add((0.0301, 0.0021))  # the same 1 mm cell: dropped
    assert len(pts) == 4
    s, p = pts.first_along(np.zeros(2), np.array([1.0, 0.0]), 0.003)[:2]
    assert math.isclose(s, 0.03)  # (0.02, 0.01) is 10 mm aside, (-0.01, 0) behind
    np.testing.assert_allclose(p, [0.03, 0.002])
    assert pts.first_along(np.zeros(2), np.array([0.0, 1.0]), 0.003) is None


def test_onset_points_keep_the_latest():
    pts = OnsetPoints(max_points=3)
    for k in range(5):
        pts.add((0.01 * k, 0.0))
    np.testing.assert_allclose(pts.points[:, 0], [0.02, 0.03, 0.04])
    pts.add((0.0, 0.0))  # its cell was forgotten with the point: kept again
    assert len(pts) == 3


def _executor_with_a_t_shape() -> PushExecutor:
    """A T seen from its contacts: the bar's outline (y 0.0..0.04, x -0.09..0.09), the stem's foot
    (x -0.03..0.03 at y = -0.1); the hull spans the concave corners between them."""
    ex = PushExecutor(ExecutionConfig())
    xs = np.linspace(-0.09, 0.09, 19)
    ex.hull.add(np.column_stack([xs, np.full_like(xs, 0.04)]))
    ex.hull.add(np.array([[-0.09, 0.0], [0.09, 0.0], [-0.03, -0.1], [0.03, -0.1], [-0.03, -0.05], [0.03, -0.05]]))
    ex.contact_radius_max = math.hypot(0.09, 0.04)
    return ex


def _fast_s(ex: PushExecutor, line_start_body: np.ndarray, direction: np.ndarray) -> float:
    # u with push direction `direction`: beta = 0, alpha = the direction's angle + pi
    ex.u = np.array([math.atan2(direction[1], direction[0]) + math.pi, 0.0])
    ex.line_start = line_start_body  # pose at the origin: table and body frames coincide
    return ex._fast_approach_s(np.zeros(3))


def test_the_fast_approach_runs_on_to_a_concave_face_seen_before():
    ex = _executor_with_a_t_shape()
    start, d = np.array([0.07, -0.12]), np.array([0.0, 1.0])  # up, under the bar's right wing
    before = _fast_s(ex, start, d)
    ex.onsets.add((0.07, -0.0))  # the wing's underside, touched on an earlier push: deep inside the hull
    c = ex.cfg
    assert math.isclose(_fast_s(ex, start, d), 0.12 - c.standoff_m - c.speed_mps * c.tick_s)
    assert _fast_s(ex, start, d) > before + ONSET_DEEPER_M


def test_a_face_on_the_hull_keeps_the_approach_as_it_was():
    ex = _executor_with_a_t_shape()
    start, d = np.array([0.0, 0.1]), np.array([0.0, -1.0])  # down onto the bar's top, a convex face
    before = _fast_s(ex, start, d)
    ex.onsets.add((0.0, 0.04))
    assert _fast_s(ex, start, d) == before
    ex.onsets.add((0.002, -0.1))  # 2 mm beside the line, but behind the bar's top
    assert _fast_s(ex, start, d) == before


def test_a_line_through_the_object_does_not_run_on_to_its_far_side():
    ex = _executor_with_a_t_shape()
    start, d = np.array([0.0, 0.1]), np.array([0.0, -1.0])
    before = _fast_s(ex, start, d)
    ex.onsets.add((0.0, -0.1))  # the stem's foot, the far side: on the hull, never run to at travel speed
    assert _fast_s(ex, start, d) == before
    inside = np.array([0.0, 0.03])  # a line that starts in contact (inside the hull) keeps its approach
    ex.onsets.add((0.0, -0.02))
    assert _fast_s(ex, inside, d) == _fast_s(_executor_with_a_t_shape(), inside, d)


def test_same_line_runs_on_to_an_onset_on_the_hull_met_by_a_push_along_this_line():
    ex = _executor_with_a_t_shape()
    ex.cfg = replace(ex.cfg, fast_approach_same_line=True)
    start, d = np.array([0.0, 0.1]), np.array([0.0, -1.0])  # down onto the bar's top, inside the radius circle
    ex.onsets.add((0.0, 0.04))  # met, but the way it was met is not known
    assert _fast_s(ex, start, d) == 0.0
    ex.onsets.add((0.0, 0.04), d, 0.06)  # met by a push down this line after 0.06 m without motion
    c = ex.cfg
    assert math.isclose(_fast_s(ex, start, d), 0.06 - c.standoff_m - c.speed_mps * c.tick_s)
    ex.cfg = replace(ex.cfg, fast_approach_same_line=False)
    assert _fast_s(ex, start, d) == 0.0  # off: the face lies on the hull, the approach is as before


def test_same_line_keeps_the_approach_for_onsets_met_from_another_side_or_after_a_shorter_approach():
    ex = _executor_with_a_t_shape()
    ex.cfg = replace(ex.cfg, fast_approach_same_line=True)
    start, d = np.array([0.0, 0.1]), np.array([0.0, -1.0])
    ex.onsets.add((0.0, -0.1), -d, 0.03)  # the stem's foot, met from below: the far side of this line
    assert _fast_s(ex, start, d) == 0.0
    turned = np.array([math.sin(0.2), -math.cos(0.2)])  # met along a line 0.2 rad off this one
    ex.onsets.add((0.0, -0.1), turned, 0.3)
    assert _fast_s(ex, start, d) == 0.0
    ex.onsets.add((0.0, -0.1), d, 0.1)  # along this line, but from 0.1 m before it: the bar lies in between
    assert _fast_s(ex, start, d) == 0.0


def test_an_onset_keeps_the_latest_push_that_met_its_cell():
    pts = OnsetPoints()
    pts.add((0.01, 0.0))
    pts.add((0.0104, 0.0003), (1.0, 0.0), 0.05)
    hit = pts.first_along(np.zeros(2), np.array([1.0, 0.0]), 0.003)
    np.testing.assert_allclose(hit.point, [0.01, 0.0])  # the first point of the cell stays
    np.testing.assert_allclose(hit.direction, [1.0, 0.0])
    assert hit.free_m == 0.05


def test_forget_contacts_drops_the_onsets():
    ex = _executor_with_a_t_shape()
    ex.onsets.add((0.07, 0.0))
    ex.forget_contacts()
    assert len(ex.onsets) == 0
