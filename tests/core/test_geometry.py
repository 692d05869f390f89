"""SE(2), control geometry (Alg. 5), data set epsilon rule."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from unopush.core import se2
from unopush.core.controls import push_direction, smoothed_start, start_point
from unopush.core.dataset import PushDataset

pose = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-4, 4))


@settings(max_examples=50, deadline=None)
@given(pose, pose, pose)
def test_se2_properties(a, b, c):
    A, B, C = se2.from_xyt(a), se2.from_xyt(b), se2.from_xyt(c)
    assert np.allclose(se2.compose(A, se2.inverse(A)), np.eye(3), atol=1e-12)
    assert np.allclose(se2.compose(se2.compose(A, B), C), se2.compose(A, se2.compose(B, C)), atol=1e-12)
    assert np.allclose(se2.to_xyt(se2.relative(A, B)), se2.relative_xyt(a, b), atol=1e-9)
    assert np.allclose(se2.to_xyt(se2.compose(A, B)), se2.compose_xyt(a, b), atol=1e-9)


def test_batched_equals_looped():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    batched = se2.to_xyt(se2.relative(se2.from_xyt(a), se2.from_xyt(b)))
    looped = np.array([se2.to_xyt(se2.relative(se2.from_xyt(x), se2.from_xyt(y))) for x, y in zip(a, b, strict=True)])
    assert np.allclose(batched, looped)


def test_distance_and_nearest_window():
    assert se2.distance([0, 0, 0], [3, 4, 2 * np.pi]) == 5.0
    assert np.isclose(se2.distance([0, 0, 0.1], [0, 0, -0.1], 0.05), 0.01)
    ref = np.array([[0, 0], [1, 0], [2, 0], [0, 0.0]])  # closed: last == first
    assert se2.nearest_waypoint([0, 0, 0], ref, start=0, window=2) == 0
    assert se2.nearest_waypoint([2, 0, 0], ref, start=1, window=2) == 2


def test_smoothed_start_on_push_line():
    R, u_prev, u = 0.12, np.array([1.0, 0.1]), np.array([1.1, 0.15])
    for r in (0.06, 0.09, 0.119):
        Pp = smoothed_start(u_prev, u, r, R, 0.3)
        assert np.isclose(np.hypot(*Pp), r)
        P, d = start_point(u, R), push_direction(u)
        v = Pp - P
        assert abs(v[0] * d[1] - v[1] * d[0]) < 1e-12 and v @ d > 0  # on the push line, ahead of P


def test_smoothed_start_hand_case_and_degenerate():
    # beta = 0: P' lies on the ray at angle alpha
    assert np.allclose(smoothed_start([np.pi / 2 - 0.1, 0.0], [np.pi / 2, 0.0], 0.05, 0.12), [0.0, 0.05], atol=1e-15)
    assert smoothed_start(None, [0, 0], 0.05) is None
    assert smoothed_start([0, 0], [1.0, 0.0], 0.05, sigma=0.3) is None  # sigma test fails
    assert smoothed_start([0, 0.2], [0, 0.2], 0.01, 0.12) is None  # |R sin b / r| > 1
    assert smoothed_start([0, 0], [0, 0], 0.0) is None  # r ~ 0
    # alpha difference is wrapped
    assert smoothed_start([2 * np.pi - 0.01, 0], [0.01, 0], 0.05) is not None


def test_epsilon_rule():
    ds = PushDataset(epsilon=0.05)
    ds.add([0.0, 0.0], [1, 0, 0])
    ds.add([1.0, 0.0], [2, 0, 0])
    assert ds.add([2 * np.pi - 0.01, 0.02], [3, 0, 0]) == 1  # wrapped alpha: replaces the first
    assert len(ds) == 2 and ds.motions[-1, 0] == 3
    ds2 = PushDataset.from_dict(ds.to_dict())
    assert np.array_equal(ds2.controls, ds.controls)
