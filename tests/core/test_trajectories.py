import time

import numpy as np
import pytest
from unopush.core import trajectories
from unopush.core.se2 import wrap_angle
from unopush.core.trajectories import (
    MAX_COORDINATE_M,
    MAX_REFERENCE_LENGTH_M,
    TrajectoryError,
    anchor_at,
    check_polyline,
    circle,
    letter,
    resample,
    square,
    tracking_errors,
    waypoints_from_csv_text,
)


def test_circle_length_and_closure():
    c = circle(0.15)
    assert abs(c.length_m - 2 * np.pi * 0.15) < 1e-3
    assert np.allclose(c.points[0, :2], c.points[-1, :2]) and np.allclose(c.points[0], 0)
    assert np.allclose(circle(0.15, clockwise=True).points[len(c) // 2, :2], [0, -0.3], atol=1e-3)


def test_csv_parsing():
    r = waypoints_from_csv_text("x,y\n0,0\n0.1,0\n# c\n\n0.1,0.1\n")
    assert len(r) == 3 and np.isclose(r.points[2, 2], np.pi / 2)
    assert len(waypoints_from_csv_text("0,0,0\n1,0,0.5").points) == 2
    for bad in ("0,0\n1,a", "0,0\n1", "0,0,0\n1,1", "x,y\n0,0", "0,0\nnan,1"):
        with pytest.raises(TrajectoryError):
            waypoints_from_csv_text(bad)
    assert issubclass(TrajectoryError, ValueError)


def test_anchor_and_errors():
    c = circle(0.1)
    a = anchor_at(c, [1.0, 2.0, np.pi / 2])
    assert np.allclose(a.points[0], [1, 2, np.pi / 2])
    assert np.allclose(a.points[len(c) // 2, :2], [0.8, 2.0], atol=1e-3)  # centre at left of heading
    mae, mx = tracking_errors(c.points[:, :2], c)
    assert mae < 1e-12 and mx < 1e-12
    sq = square(0.2)
    line = np.column_stack([np.linspace(0.0, 0.09, 10), np.full(10, 0.003)])
    mae, mx = tracking_errors(line, sq)
    assert np.isclose(mae, 0.003) and np.isclose(mx, 0.003)


def test_letters():
    for ch in "RICE":
        r = letter(ch)
        assert np.allclose(r.points[0], 0, atol=1e-12) and len(r) > 20
    with pytest.raises(TrajectoryError):
        letter("Z")


@pytest.mark.parametrize("points, needle", [
    ([[0, 0], [1e12, 0]], "beyond the limit"),
    ([[0, 0], [0, -MAX_COORDINATE_M - 0.001]], "y = -10"),
    ([[0, 0], [5, 0], [-5, 0], [5, 0], [-5, 0]], "above the limit of 20 m"),
    ([[0, 0], [float("nan"), 0]], "finite"),
])
def test_waypoints_beyond_the_bounds_are_refused_before_resampling(points, needle):
    t0 = time.perf_counter()
    with pytest.raises(TrajectoryError, match=needle):
        check_polyline(np.array(points, dtype=float))
    assert time.perf_counter() - t0 < 0.1


def test_waypoints_at_the_bounds_pass():
    check_polyline(np.array([[-MAX_COORDINATE_M, 0.0], [-MAX_COORDINATE_M + MAX_REFERENCE_LENGTH_M, 0.0]]))


def test_resample_refuses_too_many_points_before_allocating_them():
    t0 = time.perf_counter()
    with pytest.raises(TrajectoryError, match="more than"):
        resample([[0.0, 0.0], [1e12, 0.0]])  # 2.5e14 waypoints: petabytes if it were made
    assert time.perf_counter() - t0 < 0.1
    assert len(resample([[0.0, 0.0], [0.04, 0.0]], 0.004, max_points=11)) == 11
    with pytest.raises(TrajectoryError):
        resample([[0.0, 0.0], [0.04, 0.0]], 0.004, max_points=10)


def test_resample_poses_keeps_vertex_headings_and_turns_the_short_way_between():
    P = np.array([[0.0, 0.0, 3.0], [0.008, 0.0, -3.0], [0.008, 0.0, 1.0]])  # last: a turn in place
    out = trajectories.resample_poses(P, 0.004)
    np.testing.assert_allclose(out[:, :2], trajectories.resample(P, 0.004)[:, :2])
    step = wrap_angle(-3.0 - 3.0) / 2  # through pi, not through 0
    np.testing.assert_allclose(out[:, 2], wrap_angle([3.0, 3.0 + step, 1.0]))


def test_waypoint_rows_keep_the_columns_given():
    assert trajectories.waypoint_rows_from_csv_text("x,y,theta\n0,0,0.5\n1,0,0.7\n").tolist() == [[0, 0, 0.5],
                                                                                                 [1, 0, 0.7]]
    assert trajectories.waypoint_rows_from_csv_text("0,0\n1,0\n").shape == (2, 2)
