"""The one workspace type: rectangles give exactly the floats of plain interval arithmetic (what the
guard, the executor, the service's clamp and the goal check computed before), polygons are handled
by point-in-polygon, nearest-boundary-point and edge offsetting."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from unopush.core.workspace import (
    EXECUTION_MARGIN_M,
    GOAL_MARGIN_M,
    SERVICE_CLAMP_MARGIN_M,
    Workspace,
    clamp_to_workspace,
)

SIM = ((-0.22, 0.18), (-0.30, 0.30))
coord = st.floats(-1.0, 1.0, allow_nan=False)
margin = st.sampled_from([0.0, EXECUTION_MARGIN_M, SERVICE_CLAMP_MARGIN_M, 0.0123, -0.004])
points = st.lists(st.tuples(coord, coord), min_size=1, max_size=30).map(lambda p: np.array(p, dtype=float))
# a convex polygon: a hexagon and a pentagon around the origin, counter-clockwise
HEXAGON = Workspace.polygon([(math.cos(a) * 0.2, math.sin(a) * 0.2) for a in np.arange(6) * math.pi / 3])
PENTAGON = Workspace.polygon([(0.0, 0.0), (0.3, 0.0), (0.4, 0.2), (0.15, 0.35), (-0.1, 0.2)])
CUT_SQUARE = Workspace.polygon([(0, 0), (1, 0), (1, 0.9), (0.9, 1), (0, 1)])  # one corner cut off


def test_the_margins_are_the_historic_ones():
    assert (EXECUTION_MARGIN_M, SERVICE_CLAMP_MARGIN_M, GOAL_MARGIN_M) == (0.003, 0.002, 0.0)


def test_rectangle_views():
    ws = Workspace.rectangle(*SIM)
    assert ws.is_rectangle and ws.bounds == SIM and (ws.x, ws.y) == SIM
    assert ws.vertices == ((-0.22, -0.30), (0.18, -0.30), (0.18, 0.30), (-0.22, 0.30))
    assert Workspace.polygon([(0.18, 0.30), (-0.22, 0.30), (-0.22, -0.30), (0.18, -0.30)]).is_rectangle


@given(st.tuples(coord, coord), st.tuples(coord, coord), margin)
def test_rectangle_inset_is_exactly_the_interval_arithmetic(x, y, m):
    (x0, x1), (y0, y1) = sorted(x), sorted(y)
    assume(x0 < x1 and y0 < y1)
    if not (x0 + m < x1 - m and y0 + m < y1 - m):
        with pytest.raises(ValueError, match="leaves no workspace"):
            Workspace.rectangle((x0, x1), (y0, y1)).inset(m)
        return
    ins = Workspace.rectangle((x0, x1), (y0, y1)).inset(m)
    assert ins.bounds == ((x0 + m, x1 - m), (y0 + m, y1 - m)) and ins.is_rectangle


@given(points, margin)
def test_rectangle_clamp_and_contains_are_np_clip_and_the_comparisons(P, m):
    (x0, x1), (y0, y1) = SIM
    ins = Workspace.rectangle(*SIM).inset(m)
    lo, hi = [x0 + m, y0 + m], [x1 - m, y1 - m]
    assert np.array_equal(ins.clamp(P), np.clip(P, lo, hi))
    assert np.array_equal(clamp_to_workspace(P, Workspace.rectangle(*SIM), m), np.clip(P, lo, hi))
    inside = [bool(x0 + m <= p[0] <= x1 - m and y0 + m <= p[1] <= y1 - m) for p in P]
    assert ins.contains_points(P).tolist() == inside
    assert [ins.contains(*p) for p in P] == inside


def test_rectangle_boundary_is_inside():
    ws = Workspace.rectangle(*SIM)
    assert all(ws.contains(*v) for v in ws.vertices) and ws.contains(0.18, 0.0)
    assert not ws.contains(np.nextafter(0.18, 1.0), 0.0)


def test_clamp_to_workspace_without_a_workspace_returns_the_path_itself():
    path = np.array([[5.0, 5.0]])
    assert clamp_to_workspace(path, None) is path


def test_rectangle_ray_entry_is_the_slab_method():
    ws = Workspace.rectangle(*SIM)
    p = ws.ray_entry(np.array([0.25, 0.0]), np.array([-1.0, 0.0]), 0.2)
    assert math.isclose(p[0], 0.18) and p[1] == 0.0
    assert ws.ray_entry(np.array([0.25, 0.0]), np.array([-1.0, 0.0]), 0.05) is None  # too short
    assert ws.ray_entry(np.array([0.25, 0.0]), np.array([0.0, 1.0]), 1.0) is None   # parallel, beside it


@pytest.mark.parametrize("data", [{"x": [-0.1, 0.1], "y": [-0.2, 0.2]},
                                  {"polygon": [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]}])
def test_dict_round_trip(data):
    ws = Workspace.from_dict(data)
    assert ws.to_dict() == data and Workspace.from_dict(ws.to_dict()) == ws


@pytest.mark.parametrize("build, why", [
    (lambda: Workspace.rectangle((0.1, -0.1), (0, 1)), "min < max"),
    (lambda: Workspace.rectangle((0, math.nan), (0, 1)), "finite"),
    (lambda: Workspace.rectangle((0, True), (0, 1)), "two numbers"),
    (lambda: Workspace.polygon([(0, 0), (1, 0)]), "at least 3 vertices"),
    (lambda: Workspace.polygon([(0, 0), (0, 1), (1, 0)]), "counter-clockwise"),
    (lambda: Workspace.polygon([(0, 0), (1, 0), (1, 0), (0, 1)]), "coincide"),
    (lambda: Workspace.polygon([(0, 0), (1, 1), (1, 0), (0, 1)]), "turns right"),
    (lambda: Workspace.polygon([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]), "convex"),  # an L
    (lambda: Workspace.polygon([(math.cos(a), math.sin(a)) for a in np.arange(5) * 4 * math.pi / 5]), "not simple"),
    (lambda: Workspace.polygon([(0, 0), (1, 0), (2, 0), (1, 0), (1, 1)]), "turns back"),
    (lambda: Workspace.polygon([(0, 0), (1, 0), (math.inf, 1)]), "finite"),
    (lambda: Workspace.polygon([(0, 0), (1, 0), (0, 1, 2)]), r"vertex 2: expected \[x, y\]"),
    (lambda: Workspace.polygon([(0, 0), (1, 0), "ab"]), r"vertex 2: expected \[x, y\]"),
    (lambda: Workspace.polygon([(0, 0), (1, 0), (0, "1")]), "two numbers"),
    (lambda: Workspace.polygon([(0, 0), (1, 0), 3]), r"\[x, y\]"),
    (lambda: Workspace.from_dict({"x": [0, 1]}), "keys"),
    (lambda: Workspace.from_dict({"polygon": 3}), "list"),
])
def test_invalid_workspaces_are_refused(build, why):
    with pytest.raises(ValueError, match=why):
        build()


def test_polygon_contains_with_its_boundary():
    tri = Workspace.polygon([(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)])
    assert not tri.is_rectangle and tri.bounds == ((0.0, 1.0), (0.0, 1.0))
    assert tri.contains(0.2, 0.2) and tri.contains(0.5, 0.5) and tri.contains(0.0, 0.0)
    assert not tri.contains(0.6, 0.6) and not tri.contains(-0.01, 0.5)
    P = np.array([[0.3, 0.3], [0.6, 0.6], [0.5, 0.0], [1.0, 0.5], [0.25, 0.75], [np.nextafter(0.25, 1), 0.75]])
    assert tri.contains_points(P).tolist() == [True, False, True, False, True, True]  # 1e-12 m tolerance
    with pytest.raises(TypeError):
        tuple(tri)  # a polygon does not pass for its bounds


def test_polygon_clamp_is_the_nearest_boundary_point():
    tri = Workspace.polygon([(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)])
    P = np.array([[1.0, 1.0], [-1.0, -1.0], [0.5, -2.0], [0.1, 0.1]])
    assert np.allclose(tri.clamp(P), [[0.5, 0.5], [0.0, 0.0], [0.5, 0.0], [0.1, 0.1]], atol=1e-15)
    assert np.array_equal(tri.clamp(P)[3], P[3])  # inside: unchanged
    assert np.allclose(PENTAGON.clamp(np.array([[0.5, 0.1]])), [[0.38, 0.16]])  # onto the slanted edge


@given(points)
@settings(max_examples=60)
def test_polygon_clamp_lands_inside_and_is_nearest(P):
    for ws in (HEXAGON, PENTAGON, CUT_SQUARE):
        C = ws.clamp(P)
        assert ws.contains_points(C).all()
        inside = ws.contains_points(P)
        assert np.array_equal(C[inside], P[inside])
        # no vertex is nearer than the clamped point (the nearest point of a polygon's outside is on an edge)
        d = np.hypot(*(C - P).T)
        dv = np.min(np.hypot(*(P[:, None, :] - np.asarray(ws.vertices)[None]).transpose(2, 0, 1)), axis=1)
        assert np.all(d <= dv + 1e-12)


@given(st.floats(-0.05, 0.09))
@settings(max_examples=40)
def test_polygon_inset_keeps_the_distance_to_every_edge(m):
    ins = HEXAGON.inset(m)
    inradius = 0.2 * math.cos(math.pi / 6)
    assert len(ins.vertices) == 6
    # a regular hexagon stays regular: its inradius shrinks by exactly m
    for v in ins.vertices:
        assert math.isclose(math.hypot(*v), (inradius - m) / math.cos(math.pi / 6), rel_tol=1e-9)


def _edge_line_distances(ws: Workspace, P: np.ndarray) -> np.ndarray:
    """(n, m) signed distances of the points to the lines of the edges, positive inside."""
    A = np.asarray(ws.vertices)
    E = np.roll(A, -1, axis=0) - A
    N = np.stack([-E[:, 1], E[:, 0]], axis=1) / np.hypot(*E.T)[:, None]
    return ((P[:, None, :] - A[None]) * N[None]).sum(-1)


def test_polygon_inset_drops_edges_that_vanish_and_refuses_too_much():
    for ws, m in ((PENTAGON, 0.05), (CUT_SQUARE, 0.1), (CUT_SQUARE, 0.2)):
        ins = ws.inset(m)
        d = _edge_line_distances(ws, np.asarray(ins.vertices))
        assert np.all(d >= m - 1e-12)                                   # every vertex m inside every edge
        assert np.all(np.sum(np.isclose(d, m, atol=1e-12), axis=1) >= 2)  # ... and on two offset edges
    # past 0.17 m the cut corner's edge vanishes: what is left is the inset square (up to rounding)
    assert len(CUT_SQUARE.inset(0.1).vertices) == 5 and len(CUT_SQUARE.inset(0.2).vertices) == 4
    assert np.allclose(CUT_SQUARE.inset(0.2).bounds, ((0.2, 0.8), (0.2, 0.8)), atol=1e-15)
    assert PENTAGON.inset(0.0) is PENTAGON
    with pytest.raises(ValueError, match="leaves no workspace"):
        PENTAGON.inset(0.5)


def test_polygon_ray_entry_is_the_first_boundary_crossing():
    p = HEXAGON.ray_entry(np.array([-1.0, 0.0]), np.array([1.0, 0.0]), 2.0)
    assert np.allclose(p, [-0.2, 0.0])
    assert HEXAGON.ray_entry(np.array([-1.0, 0.0]), np.array([1.0, 0.0]), 0.5) is None
    assert HEXAGON.ray_entry(np.array([-1.0, 1.0]), np.array([1.0, 0.0]), 5.0) is None
    start = np.array([0.0, 0.0])
    assert HEXAGON.ray_entry(start, np.array([1.0, 0.0]), 1.0) is start
    # at the cut corner of the square: through the slanted edge
    assert np.allclose(CUT_SQUARE.ray_entry(np.array([1.2, 1.2]), np.array([-1.0, -1.0]), 1.0), [0.95, 0.95])


def _hull(P: np.ndarray) -> list[tuple[float, float]]:
    """Counter-clockwise convex hull (monotone chain), collinear points dropped."""
    pts = sorted(set(map(tuple, P.tolist())))

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return lower[:-1] + upper[:-1]


@given(st.lists(st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)), min_size=3, max_size=12),
       st.floats(0.0005, 0.05), points)
@settings(max_examples=80)
def test_random_convex_polygons_inset_and_clamp(cloud, m, P):
    hull = _hull(np.array(cloud))
    assume(len(hull) >= 3)
    try:
        ws = Workspace.polygon(hull)
    except ValueError:
        assume(False)  # a sliver whose area rounds away
    try:
        ins = ws.inset(m)
    except ValueError as exc:
        assert "leaves no workspace" in str(exc)
        return
    assert np.all(_edge_line_distances(ws, np.asarray(ins.vertices)) >= m - 1e-9)
    assert ws.contains_points(np.asarray(ins.vertices)).all()
    C = ins.clamp(P)
    assert ins.contains_points(C).all() and ws.contains_points(C).all()


@pytest.mark.parametrize("ws", [Workspace.rectangle((-0.22, 0.18), (-0.30, 0.30)), PENTAGON])
def test_outside_distance_is_zero_inside_and_the_distance_beside_an_edge(ws):
    rng = np.random.default_rng(0)
    P = rng.uniform(-0.6, 0.6, (400, 2))
    d = ws.outside_distance(P)
    inside = ws.contains_points(P)
    assert np.all(d[inside] <= 1e-12) and np.all(d[~inside] > 0.0)
    exact = ws._nearest_on_boundary(P[~inside])[1]
    assert np.all(d[~inside] <= exact + 1e-12)  # a lower bound beyond a corner
    assert ws.outside_distance(P.reshape(20, 20, 2)).shape == (20, 20)


def test_outside_distance_beside_an_edge_of_the_rectangle():
    ws = Workspace.rectangle((-0.22, 0.18), (-0.30, 0.30))
    assert ws.outside_distance(np.array([0.19, 0.0])) == pytest.approx(0.01)
    assert ws.outside_distance(np.array([0.0, -0.33])) == pytest.approx(0.03)
