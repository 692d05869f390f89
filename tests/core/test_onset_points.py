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


def _executor_with_a_t_shape(**cfg) -> PushExecutor:
    """A T seen from its contacts: the bar's outline (y 0.0..0.04, x -0.09..0.09), the stem's foot
    (x -0.03..0.03 at y = -0.1); the hull spans the concave corners between them."""
    ex = PushExecutor(ExecutionConfig(**cfg))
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


def _along_the_stem_edge() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A line 4 mm inside the T's hull edge from the bar's right end to the stem's foot, started 30 mm
    outside the hull, and a point 80 mm along it: 4 mm deep in the hull, 57 mm past the line's entry."""
    a, b = np.array([0.09, 0.0]), np.array([0.03, -0.1])
    d = (b - a) / np.linalg.norm(b - a)
    inward = np.array([d[1], -d[0]])
    start = a - 0.03 * d + 0.004 * inward
    return start, d, start + 0.08 * d


def test_same_line_runs_on_to_a_concave_face_near_the_hull_edge_met_along_this_line():
    ex = _executor_with_a_t_shape(fast_approach_same_line=False)
    start, d, onset = _along_the_stem_edge()
    before = _fast_s(ex, start, d)
    ex.onsets.add(onset, d, 0.08)  # met by a push down this line after 0.08 m without motion
    assert _fast_s(ex, start, d) == before  # off: 4 mm deep is not deep enough for the deep-in-the-hull rule
    ex.cfg = replace(ex.cfg, fast_approach_same_line=True)
    c = ex.cfg
    assert math.isclose(_fast_s(ex, start, d), 0.08 - c.standoff_m - c.speed_mps * c.tick_s)


def test_same_line_leaves_a_face_where_the_line_enters_the_hull_and_onsets_not_met_along_it():
    ex = _executor_with_a_t_shape()
    ex.cfg = replace(ex.cfg, fast_approach_same_line=True)
    start, d = np.array([0.0, 0.1]), np.array([0.0, -1.0])  # down onto the bar's top: a convex face
    ex.onsets.add((0.0, 0.04), d, 0.06)
    assert _fast_s(ex, start, d) == 0.0
    ex = _executor_with_a_t_shape()
    ex.cfg = replace(ex.cfg, fast_approach_same_line=True)
    start, d, onset = _along_the_stem_edge()
    ex.onsets.add(onset)  # met, but the way it was met is not known
    assert _fast_s(ex, start, d) == _fast_s(_executor_with_a_t_shape(), start, d)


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


def _control_along(start: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The control u whose push line is ``start + s d``: P where the line enters the virtual circle."""
    R = ExecutionConfig().virtual_radius_m
    b, q = float(start @ d), float(start @ start) - R * R
    P = start + d * (-b - math.sqrt(b * b - q))
    alpha = math.atan2(P[1], P[0])
    return np.array([alpha, math.atan2(-d[1], -d[0]) - alpha])


def test_a_pusher_still_in_the_pocket_backs_off_along_the_line_instead_of_hopping_round_the_hull():
    start, d, onset = _along_the_stem_edge()
    u = _control_along(start, d)
    ended = onset + 0.004 * d  # where the last push along this line ended
    ex = _executor_with_a_t_shape()
    ex.cfg = replace(ex.cfg, fast_approach_same_line=True)
    ex.onsets.add(onset, d, 0.08)
    assert ex.start(u, np.zeros(3), ended) and ex.phase == "hop"
    c = ex.cfg
    back = onset - d * (c.standoff_m + c.speed_mps * c.tick_s)
    assert len(ex.hop_route) == 1
    np.testing.assert_allclose(ex.hop_route[0], back, atol=1e-9)
    assert ex.hop_contact_s == c.standoff_m + c.speed_mps * c.tick_s
    # off the line by more than ONSET_LINE_M, or with the option off: the hop goes out round the hull
    for cfg, pusher in ((ex.cfg, ended + 0.006 * np.array([-d[1], d[0]])),
                        (ExecutionConfig(fast_approach_same_line=False), ended)):
        other = _executor_with_a_t_shape()
        other.cfg = cfg
        other.onsets.add(onset, d, 0.08)
        other.start(u, np.zeros(3), pusher)
        assert other.phase != "hop" or len(other.hop_route) > 1 or not np.allclose(other.hop_route[0], back)
