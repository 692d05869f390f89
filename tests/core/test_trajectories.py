import numpy as np
import pytest
from unopush.core.trajectories import (
    TrajectoryError,
    anchor_at,
    circle,
    letter,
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
