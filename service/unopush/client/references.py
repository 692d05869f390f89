"""Typed references for the Python API: the contract's reference models with positional constructors.

``Circle(0.15)`` is a ``protocol.CircleRef`` (a subclass adding only the constructor), so everything
that takes a contract reference takes these, and what goes on the wire is exactly the contract's
message::

    from unopush import Circle, Letter, Square, Waypoints

    Circle(0.15, clockwise=True)        # CircleRef(radius_m=0.15, clockwise=True)
    Square(0.2)                         # SquareRef(side_m=0.2)
    Letter("R", height_m=0.2)           # LetterRef(letter="R", height_m=0.2)
    Waypoints([[0, 0], [0.03, 0]])      # WaypointsRef(points=...), rows x, y or x, y, theta
    Waypoints.from_csv("line.csv")      # the file's x,y[,theta] rows, theta kept when given
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from unopush.core.trajectories import waypoint_rows_from_csv_text
from unopush.protocol import CircleRef, LetterRef, SquareRef, WaypointsRef


class Circle(CircleRef):
    """A circle starting at the anchor heading +x, its centre ``radius_m`` to the left (right if ``clockwise``)."""

    def __init__(self, radius_m: float = 0.15, *, clockwise: bool = False, **fields: Any):
        super().__init__(radius_m=radius_m, clockwise=clockwise, **fields)


class Square(SquareRef):
    """A square of ``side_m`` starting at the middle of its bottom edge heading +x, turning left."""

    def __init__(self, side_m: float = 0.2, **fields: Any):
        super().__init__(side_m=side_m, **fields)


class Letter(LetterRef):
    """One of the letters R, I, C, E as one stroke ``height_m`` high."""

    def __init__(self, letter: str, height_m: float = 0.2, **fields: Any):
        super().__init__(letter=letter, height_m=height_m, **fields)


class Waypoints(WaypointsRef):
    """A polyline of rows ``x, y`` or ``x, y, theta`` (m, m, rad); a theta column is the heading the
    object should have at each waypoint (without it, headings follow the path)."""

    def __init__(self, points: Any, **fields: Any):
        super().__init__(points=np.asarray(points, dtype=float).tolist(), **fields)

    @classmethod
    def from_csv(cls, path: str | Path) -> Waypoints:
        """The ``x,y[,theta]`` rows of a CSV file (``unopush.core.trajectories.waypoint_rows_from_csv_text``)."""
        return cls(waypoint_rows_from_csv_text(Path(path).read_text()))
