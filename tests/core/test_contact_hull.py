"""The contact hull (core/contact_hull.py) and the executor's hull hop (core/execution.py)."""

import math

import numpy as np
from unopush.core.contact_hull import ContactHull, convex_hull, line_entry, ray_exit, swept_contact
from unopush.core.controls import body_to_table_point, table_to_body_point
from unopush.core.execution import ExecutionConfig, PushExecutor

SQUARE = np.array([[0.05, -0.05], [0.05, 0.05], [-0.05, 0.05], [-0.05, -0.05]])


def _box_outline(hx: float, hy: float, n: int = 400) -> np.ndarray:
    """Points on the outline of a box (half sizes hx, hy), every direction."""
    a = np.linspace(-math.pi, math.pi, n, endpoint=False)
    d = np.stack([np.cos(a), np.sin(a)], 1)
    t = np.minimum(hx / np.maximum(np.abs(d[:, 0]), 1e-12), hy / np.maximum(np.abs(d[:, 1]), 1e-12))
    return d * t[:, None]


def test_convex_hull_is_counter_clockwise_and_drops_interior_points():
    pts = np.vstack([SQUARE, [[0.0, 0.0], [0.01, 0.02]]])
    V = convex_hull(pts)
    assert len(V) == 4
    area = 0.5 * np.sum(V[:, 0] * np.roll(V[:, 1], -1) - np.roll(V[:, 0], -1) * V[:, 1])
    assert area > 0 and math.isclose(area, 0.01)


def test_ray_exit_and_line_entry_on_a_square():
    V = convex_hull(SQUARE)
    r = ray_exit(V, np.array([0.0, math.pi / 4, math.pi]))
    assert np.allclose(r, [0.05, 0.05 * math.sqrt(2), 0.05])
    s = line_entry(V, np.array([0.12, 0.01]), np.array([-1.0, 0.0]))
    assert math.isclose(s, 0.07)
    assert line_entry(V, np.array([0.12, 0.08]), np.array([-1.0, 0.0])) is None  # passes above


def test_uncovered_sectors_are_passed_on_the_fallback_circle():
    hull = ContactHull(cap_m=0.15)
    outline = _box_outline(0.1, 0.05)
    hull.add(outline[outline[:, 1] < 0.0])  # the -y half only
    pts = np.array(hull.route(np.array([0.1, 0.01]), np.array([-0.1, 0.01]), 0.004, 0.05)[:-1])
    phi = np.arctan2(pts[:, 1], pts[:, 0])
    r = np.hypot(pts[:, 0], pts[:, 1])
    over = (phi > 0.5) & (phi < 2.6)
    assert over.any() and (r[over] >= 0.15 - 1e-9).all()  # the short way over +y, on the cap circle


def test_coverage_needs_every_sector_involved():
    hull = ContactHull(bin_rad=0.2, min_points=8)
    assert not hull.covered(0.0, 0.5)
    right = _box_outline(0.1, 0.05)
    hull.add(right[np.abs(np.arctan2(right[:, 1], right[:, 0])) < 1.0])  # only the +x side was pushed
    assert hull.usable() is False or not hull.covered(math.pi, 0.0)
    assert not hull.covered(0.0, math.pi)
    hull.add(right)
    assert hull.usable() and hull.covered(0.0, math.pi) and hull.covered(1.0, -2.5)


def test_route_goes_round_the_grown_hull():
    hull = ContactHull()
    hull.add(_box_outline(0.1, 0.05))
    a, b = np.array([0.1, 0.0]), np.array([-0.1, 0.01])  # opposite faces
    pts = hull.route(a, b, 0.004, 0.05)
    assert len(pts) > 50  # half way round in 0.05 rad steps
    assert (hull.outside_by(np.array(pts[:-1])) > 0.003).all()  # never within 3 mm of the hull
    assert np.hypot(*np.array(pts[:-1]).T).max() < 0.12  # the cap radius only where not covered
    assert np.allclose(pts[-1], b)
    assert not hull.clear_segment(a, b) and hull.clear_segment(a, np.array([0.1, 0.03]))  # along a face


def _executor_with_hull() -> PushExecutor:
    ex = PushExecutor(ExecutionConfig())
    ex.hull.add(_box_outline(0.1 + 0.005, 0.05 + 0.005))  # the pusher (5 mm) centre on the grown box
    ex.contact_radius_max = 0.11
    return ex


def test_hull_hop_starts_just_before_contact_without_a_reposition():
    ex = _executor_with_hull()
    pose = np.array([0.2, -0.1, 0.3])
    pusher = body_to_table_point(pose, np.array([0.105, 0.0]))  # in contact with the +x face
    u = np.array([math.pi / 2, 0.0])  # push the +y face towards -y, through the centre
    assert ex.start(u, pose, pusher, u_prev=np.array([0.0, 0.0]))
    step = ex.tick(pose, pusher)
    assert step.phase == "hop" and math.isclose(step.speed_mps, ex.cfg.travel_speed_mps)
    goal = table_to_body_point(pose, body_to_table_point(pose, ex.hop_goal))
    assert np.allclose(goal, [0.0, 0.055 + ex.cfg.standoff_m], atol=1e-9)
    # follow the hop: the pusher never comes closer than the margin's 98 % to the hull
    for _ in range(40):
        pusher = step.path[-1]
        assert ex.hull.outside_by(table_to_body_point(pose, pusher)[None])[0] > -1e-9
        step = ex.tick(pose, pusher)
        if step.phase != "hop":
            break
    assert step.phase == "approach"
    out = ex.tick(pose, pusher)
    assert out.speed_mps == ex.cfg.speed_mps


def test_without_coverage_the_executor_repositions_as_before():
    ex = PushExecutor(ExecutionConfig())
    pose = np.zeros(3)
    assert not ex.start(np.array([math.pi / 2, 0.0]), pose, np.array([0.12, 0.0]))
    assert ex.tick(pose, np.array([0.12, 0.0])).phase == "reposition"
    off = PushExecutor(ExecutionConfig(hull_hop=False))
    off.hull.add(_box_outline(0.105, 0.055))
    assert not off.start(np.array([math.pi / 2, 0.0]), pose, np.array([0.105, 0.0]))


def test_a_touch_during_the_hop_grows_the_hull():
    ex = _executor_with_hull()
    pose = np.zeros(3)
    pusher = np.array([0.105, 0.0])
    assert ex.start(np.array([math.pi / 2, 0.0]), pose, pusher, u_prev=np.zeros(2))
    n = len(ex.hull)
    moved = pose + np.array([0.002, 0.0, 0.0])
    step = ex.tick(moved, pusher)
    assert len(ex.hull) == n + 1 and ex.hop_touches == 1 and step.phase == "hop"


def test_swept_contact_is_the_segment_point_nearest_the_body_origin():
    a, b = np.array([0.07, -0.06]), np.array([0.07, -0.01])
    assert np.allclose(swept_contact(a, b), [0.07, -0.01])  # nearest at the end
    assert np.allclose(swept_contact(np.array([0.08, 0.03]), np.array([0.03, 0.08])), [0.055, 0.055])  # mid-way
    assert np.allclose(swept_contact(a, a), a)  # no motion: the point itself


def test_a_hop_that_clips_a_corner_learns_where_it_swept_past_not_where_the_tick_ended():
    """At travel speed a tick moves the pusher 5 mm; the tick that clipped the corner ends past it. The
    hull learns the swept segment's point nearest the object's origin, half-way round the corner."""
    ex = _executor_with_hull()
    pose = np.zeros(3)
    assert ex.start(np.array([math.pi / 2, 0.0]), pose, np.array([0.105, 0.0]), u_prev=np.zeros(2))
    moved = pose + np.array([0.002, 0.0, 0.0])
    before, after = np.array([0.1132, 0.0556]), np.array([0.1109, 0.0600])  # 5 mm past the +x,+y corner
    ex.tick(pose, before)
    ex.tick(moved, after)  # the corner was touched on the way from before to after
    learned = ex.hull.points[-1]
    end = table_to_body_point(moved, after)
    assert np.allclose(learned, swept_contact(table_to_body_point(moved, before), end))
    assert np.hypot(*(learned - end)) > 0.002


def test_reachable_flags_pushes_from_beyond_the_workspace_edge():
    from unopush.core.workspace import Workspace

    ex = PushExecutor(ExecutionConfig(workspace=Workspace.rectangle((-0.22, 0.18), (-0.30, 0.30))))
    ex.hull.add(_box_outline(0.105, 0.055))
    ex.contact_radius_max = 0.11
    pose = np.array([0.10, 0.0, 0.0])  # the +x face's contact at x = 0.205: beyond the edge
    U = np.array([[0.0, 0.0], [math.pi, 0.0], [math.pi / 2, 0.0]])
    assert ex.reachable(U, pose).tolist() == [False, True, True]
    assert PushExecutor(ExecutionConfig()).reachable(U, pose).all()  # no workspace: all


def test_fast_approach_stops_outside_the_largest_contact_radius():
    ex = PushExecutor(ExecutionConfig(hull_hop=False))
    ex.contact_radius_max = 0.06
    pose = np.zeros(3)
    pusher = np.array([0.09, 0.0])  # at the line start: the clearance circle, 0.06 + 0.03
    ex.start(np.array([0.0, 0.0]), pose, pusher)
    step = ex.tick(pose, pusher)
    assert step.phase == "approach" and step.speed_mps == ex.cfg.travel_speed_mps
    assert math.isclose(ex.fast_s, 0.09 - 0.06 - ex.cfg.standoff_m)
    pusher = np.array([0.06 + ex.cfg.standoff_m, 0.0])
    assert ex.tick(pose, pusher).speed_mps == ex.cfg.speed_mps


def test_the_same_push_again_continues_without_a_hop():
    ex = _executor_with_hull()
    pose = np.zeros(3)
    u = np.array([0.0, 0.0])  # push the +x face towards -x through the centre
    pusher = np.array([0.105 + 0.001, 0.0])  # where the last push left it: on that line, at the face
    assert ex.start(u, pose, pusher, u_prev=u)
    assert ex.phase == "approach" and np.allclose(ex.line_start, pusher)
    assert math.isclose(ex.contact_s, 0.001, abs_tol=1e-9)  # the face is 1 mm ahead
    assert ex.tick(pose, pusher).speed_mps == ex.cfg.speed_mps


def test_an_entry_on_an_untouched_part_is_refused_unless_asked_for():
    """A box touched all round but near one corner: the outline's corner extension there bounds the
    box, and a push line into that corner enters it more than gap_m from every contact."""
    hull = ContactHull(gap_m=0.01, cap_m=0.2)
    outline = _box_outline(0.1, 0.05)
    hull.add(outline[np.hypot(outline[:, 0] - 0.1, outline[:, 1] - 0.05) > 0.03])
    start, direction = np.array([0.2, 0.15]), np.array([-1.0, -1.0]) / math.sqrt(2)
    assert hull.entry(start, direction) is None
    p = hull.entry(start, direction, touched_only=False)
    assert p is not None and np.hypot(*(hull.points - p).T).min() > 0.01
    # the extension is an outer bound of the (convex) box: the entry lies on it, at the corner
    assert np.allclose(p, [0.1, 0.05], atol=1e-3)


def test_with_untouched_entries_the_hop_ends_before_the_outline_not_on_the_clearance_circle():
    outline = _box_outline(0.105, 0.055)
    corner = np.array([0.105, 0.055])
    touched = outline[np.hypot(*(outline - corner).T) > 0.012]  # a hole wider than gap_m, narrower than a sector
    u = np.array([math.atan2(0.055, 0.105), 0.0])  # from the corner's side, through the centre
    goals = {}
    for on in (False, True):
        ex = PushExecutor(ExecutionConfig(hull_untouched_entries=on))
        ex.hull.add(touched)
        ex.contact_radius_max = float(np.hypot(*touched.T).max())
        pose, pusher = np.zeros(3), np.array([0.0, -0.06])  # in contact below
        assert ex.start(u, pose, pusher, u_prev=np.array([-math.pi / 2, 0.0]))
        goals[on] = np.hypot(*ex.hop_goal)
    assert math.isclose(goals[False], ex.clear_radius())  # out to the clearance circle, as before
    assert math.isclose(goals[True], np.hypot(*corner) + ex.cfg.standoff_m, abs_tol=2e-3)


def test_a_hop_that_hovers_next_to_its_end_gives_way_to_the_approach():
    """A perception run hovered 1.05 mm from a hop's end for 200 ticks, pulled back and forth by the
    route's last points: a hop that stops getting nearer within 3 mm of its end has arrived."""
    ex = _executor_with_hull()
    pose = np.array([0.2, -0.1, 0.3])
    pusher = body_to_table_point(pose, np.array([0.105, 0.0]))
    assert ex.start(np.array([math.pi / 2, 0.0]), pose, pusher, u_prev=np.array([0.0, 0.0]))
    step = ex.tick(pose, pusher)
    for _ in range(40):  # follow the hop until 1.5 mm short of its end
        end = body_to_table_point(pose, ex.hop_route[-1])
        if np.hypot(*(end - step.path[-1])) < 0.0015:
            break
        pusher = step.path[-1]
        step = ex.tick(pose, pusher)
    end = body_to_table_point(pose, ex.hop_route[-1])
    hover = end + (pusher - end) / np.hypot(*(pusher - end)) * 0.0015  # 1.5 mm off, arrive_tol is 1 mm
    phases = [ex.tick(pose, hover + (0.0002 * (-1) ** k, 0.0)).phase for k in range(6)]
    assert phases[:2] == ["hop", "hop"] and "approach" in phases[2:5], phases
    assert np.allclose(ex.line_start, end)  # the approach starts at the hop's end, as on arrival


def test_a_hop_whose_pusher_stands_still_skips_the_point_behind_it():
    """A pusher past the route's first point, beside it, went back to it every tick and ended each tick
    where it began (200 ticks on a random T-shape): once it has stood still for 3 ticks the hop skips
    that point, if the straight way to the next one is clear of the hull."""
    ex = _executor_with_hull()
    pose = np.array([0.2, -0.1, 0.3])
    pusher = body_to_table_point(pose, np.array([0.105, 0.0]))
    assert ex.start(np.array([math.pi / 2, 0.0]), pose, pusher, u_prev=np.array([0.0, 0.0]))
    route = [q.copy() for q in ex.hop_route]
    assert len(route) > 5
    out = route[2] / np.hypot(*route[2])  # outward at the third point: clear of the hull, far from the end
    stuck = body_to_table_point(pose, route[2] + 0.002 * out)
    lengths = []
    for _ in range(4):
        assert ex.tick(pose, stuck).phase == "hop"
        lengths.append(len(ex.hop_route))
    assert lengths[:3] == [lengths[0]] * 3 and lengths[3] < lengths[0]  # the 4th tick, after 3 still ones
    assert np.allclose(ex.hop_route[-1], route[-1])  # the hop still ends where it was planned to
    # a pusher that moves on (every hop tick moves it about 5 mm) never skips
    ex2 = _executor_with_hull()
    assert ex2.start(np.array([math.pi / 2, 0.0]), pose, pusher, u_prev=np.array([0.0, 0.0]))
    n = len(ex2.hop_route)
    for k in range(5):
        ex2.tick(pose, stuck + (0.0, 0.005 * k))
    assert len(ex2.hop_route) == n


def test_a_hop_whose_pusher_swings_to_and_fro_skips_the_point_behind_it():
    """Two route points behind the pusher: each tick's path went back to them and on, and the pusher
    swung 2 mm to and fro for 200 ticks (a random L-shape). Back where it was two ticks before, three
    ticks running, counts as standing still."""
    ex = _executor_with_hull()
    pose = np.array([0.2, -0.1, 0.3])
    pusher = body_to_table_point(pose, np.array([0.105, 0.0]))
    assert ex.start(np.array([math.pi / 2, 0.0]), pose, pusher, u_prev=np.array([0.0, 0.0]))
    route = [q.copy() for q in ex.hop_route]
    out = route[2] / np.hypot(*route[2])
    swing = [body_to_table_point(pose, route[2] + d * out) for d in (0.002, 0.004)]
    lengths = []
    for k in range(5):
        assert ex.tick(pose, swing[k % 2]).phase == "hop"
        lengths.append(len(ex.hop_route))
    assert lengths[:4] == [lengths[0]] * 4 and lengths[4] < lengths[0], lengths
    assert np.allclose(ex.hop_route[-1], route[-1])
