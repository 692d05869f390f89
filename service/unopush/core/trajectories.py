"""Reference trajectories: waypoints ``(M, 3)`` = (x, y, heading) in metres / radians.

Builders return references that START AT THE ORIGIN HEADING +x; ``anchor_at`` moves one so it
starts at the object's pose. Headings follow the path direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from unopush.core.se2 import compose_xyt, relative_xyt, wrap_angle
from unopush.errors import UnoPushError

#: Default waypoint spacing (m), as in the paper's set-up notes (4 mm).
SPACING_M = 0.004
#: Longest reference polyline (m) a goal may give: far more than any table, and resampled at the
#: default spacing it is 5000 waypoints (the endpoints refuse pusher paths above 20 m too).
MAX_REFERENCE_LENGTH_M = 20.0
#: Largest |x| or |y| (m) of a given waypoint: a table-frame coordinate this far out is no table's.
MAX_COORDINATE_M = 10.0
#: Most waypoints ``resample`` produces: checked before anything is allocated.
MAX_RESAMPLED_POINTS = 200_000


class TrajectoryError(UnoPushError, ValueError):
    """A reference cannot be built or parsed (bad CSV row, too few points, bad parameter)."""


@dataclass(frozen=True)
class Reference:
    """Waypoints ``points`` (M, 3) (m, m, rad) and their nominal spacing (m)."""

    points: np.ndarray
    spacing_m: float = SPACING_M

    def __len__(self) -> int:
        return len(self.points)

    @property
    def length_m(self) -> float:
        """Polyline length (m)."""
        return float(np.hypot(*np.diff(self.points[:, :2], axis=0).T).sum())


def _headings(xy: np.ndarray) -> np.ndarray:
    """Heading of each point = direction of the segment ending at it (first: of the first segment)."""
    d = np.diff(xy, axis=0)
    h = np.arctan2(d[:, 1], d[:, 0])
    return np.concatenate([h[:1], h])


def check_polyline(points_xy, max_length_m: float = MAX_REFERENCE_LENGTH_M,
                   max_coordinate_m: float = MAX_COORDINATE_M) -> None:
    """Raise ``TrajectoryError`` unless the given waypoints ``(K, 2)`` are finite, within
    ``max_coordinate_m`` of the origin on each axis and at most ``max_length_m`` long in total —
    the bounds of a goal's waypoints, checked before anything is resampled."""
    P = np.asarray(points_xy, dtype=float)[:, :2]
    if not np.isfinite(P).all():
        raise TrajectoryError("waypoints must be finite")
    if len(P) and np.abs(P).max() > max_coordinate_m:
        k, axis = np.unravel_index(int(np.argmax(np.abs(P))), P.shape)
        raise TrajectoryError(f"waypoint {k} has {'xy'[axis]} = {P[k, axis]:.4g} m, beyond the "
                              f"limit of +-{max_coordinate_m:g} m")
    length = float(np.hypot(*np.diff(P, axis=0).T).sum()) if len(P) > 1 else 0.0
    if length > max_length_m:
        raise TrajectoryError(f"waypoints are {length:.4g} m long, above the limit of {max_length_m:g} m")


def resample(points, spacing: float = SPACING_M, max_points: int = MAX_RESAMPLED_POINTS) -> np.ndarray:
    """Resample a polyline ``(K, 2|3)`` to spacing <= ``spacing`` (m), keeping every vertex.

    Each segment is split evenly, so corners stay exact; zero-length segments are dropped.
    Headings (output column 2) are recomputed along the path; the heading at a corner vertex is
    that of the incoming segment, the next waypoint already has the outgoing one. More than
    ``max_points`` waypoints raise ``TrajectoryError`` before they are made.
    """
    if spacing <= 0:
        raise TrajectoryError(f"spacing must be > 0, got {spacing}")
    P = np.asarray(points, dtype=float)[:, :2]
    if len(P) < 2:
        raise TrajectoryError("a reference needs at least two points")
    if not np.isfinite(P).all():
        raise TrajectoryError("a reference needs finite points")
    counts = _segment_counts(P, spacing)
    if 1 + sum(counts) > max_points:
        raise TrajectoryError(f"resampled at {spacing:g} m the reference has {1 + sum(counts)} waypoints, "
                              f"more than {max_points}")
    out = [P[:1]]
    for a, b, n in zip(P[:-1], P[1:], counts, strict=True):
        if n == 0:
            continue
        f = np.arange(1, n + 1)[:, None] / n
        out.append(a + f * (b - a))
    xy = np.vstack(out)
    if len(xy) < 2:
        raise TrajectoryError("reference has zero length")
    return np.column_stack([xy, _headings(xy)])


def _segment_counts(P: np.ndarray, spacing: float) -> list[int]:
    """How many steps of at most ``spacing`` each segment of the polyline ``P`` (K, 2) is split into."""
    return [math.ceil(np.hypot(*(b - a)) / spacing - 1e-9) for a, b in zip(P[:-1], P[1:], strict=True)]


def resample_poses(points, spacing: float = SPACING_M, max_points: int = MAX_RESAMPLED_POINTS) -> np.ndarray:
    """``resample`` for waypoints that carry their own heading ``(K, 3)`` (x, y, theta): the positions as
    ``resample`` makes them, the given heading kept at every vertex and turned linearly (the short
    way round) along each segment. At a repeated position (a zero-length segment) the later heading wins."""
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3:
        raise TrajectoryError(f"waypoints with headings need 3 columns (x, y, theta), got shape {P.shape}")
    xy = resample(P, spacing, max_points)[:, :2]
    thetas = [P[:1, 2]]
    for a, b, n in zip(P[:-1], P[1:], _segment_counts(P[:, :2], spacing), strict=True):
        if n == 0:
            thetas[-1] = np.concatenate([thetas[-1][:-1], b[2:3]])
            continue
        thetas.append(a[2] + np.arange(1, n + 1) / n * wrap_angle(b[2] - a[2]))
    return np.column_stack([xy, wrap_angle(np.concatenate(thetas))])


def circle(radius: float, centre=(0.0, 0.0), clockwise: bool = False, spacing: float = SPACING_M) -> Reference:
    """Full circle starting at ``centre`` heading +x, turning left (centre of curvature at
    ``centre + (0, radius)``) or right if ``clockwise``. ``centre`` is the START point (m); the
    circle's own centre is offset by +-radius in y. Closed: the last waypoint equals the first."""
    if radius <= 0:
        raise TrajectoryError(f"radius must be > 0, got {radius}")
    n = max(8, math.ceil(2 * math.pi * radius / spacing))
    phi = np.linspace(0.0, 2 * math.pi, n + 1)
    sgn = -1.0 if clockwise else 1.0
    x = centre[0] + radius * np.sin(phi)
    y = centre[1] + sgn * radius * (1.0 - np.cos(phi))
    heading = np.arctan2(np.sin(sgn * phi), np.cos(sgn * phi))
    return Reference(np.column_stack([x, y, heading]), 2 * math.pi * radius / n)


def square(side: float, spacing: float = SPACING_M) -> Reference:
    """Square of ``side`` (m) starting at the middle of its bottom edge heading +x, turning left.

    Corners are sharp (90 degree heading jump between consecutive waypoints); no rounding.
    """
    if side <= 0:
        raise TrajectoryError(f"side must be > 0, got {side}")
    h = side / 2
    poly = [(0, 0), (h, 0), (h, side), (-h, side), (-h, 0), (0, 0)]
    return Reference(resample(poly, spacing), spacing)


def _letter_polyline(ch: str, H: float) -> list[tuple[float, float]]:
    w = 0.6 * H
    if ch == "I":
        return [(0, 0), (0, H)]
    if ch == "R":
        return [(0, 0), (0, H), (0.7 * w, H), (w, 0.85 * H), (w, 0.65 * H), (0.7 * w, 0.5 * H),
                (0, 0.5 * H), (w, 0)]
    if ch == "C":
        a = np.linspace(math.radians(60), math.radians(300), 25)
        r = H / 2
        return [(r * math.cos(t), r + r * math.sin(t)) for t in a]
    if ch == "E":  # one continuous stroke: the middle bar is pushed out and back (180 deg turns)
        return [(w, H), (0, H), (0, 0.5 * H), (0.8 * w, 0.5 * H), (0, 0.5 * H), (0, 0), (w, 0)]
    raise TrajectoryError(f"unknown letter {ch!r} (have R, I, C, E)")


def letter(ch: str, height: float = 0.2, spacing: float = SPACING_M) -> Reference:
    """Letter R, I, C or E as one continuous polyline of ``height`` (m), normalised to start at
    the origin heading +x (so ``anchor_at`` places it at the object)."""
    pts = resample(_letter_polyline(ch.upper(), height), spacing)
    return Reference(_normalise_start(pts), spacing)


def _normalise_start(points: np.ndarray) -> np.ndarray:
    return relative_xyt(points[0], points)


def anchor_at(reference: Reference | np.ndarray, start_pose_xyt) -> Reference:
    """Rigidly move a reference so its first waypoint coincides with ``start_pose_xyt``
    (position and heading): every waypoint Y_j becomes start . Y_0^-1 . Y_j."""
    pts = reference.points if isinstance(reference, Reference) else np.asarray(reference, dtype=float)
    spacing = reference.spacing_m if isinstance(reference, Reference) else SPACING_M
    moved = compose_xyt(np.asarray(start_pose_xyt, dtype=float), relative_xyt(pts[0], pts))
    return Reference(moved, spacing)


def translate_to(reference: Reference, start_xy) -> Reference:
    """Shift a reference so its first waypoint lies at ``start_xy``; directions and headings unchanged."""
    pts = np.array(reference.points, dtype=float)
    pts[:, :2] += np.asarray(start_xy, dtype=float)[:2] - pts[0, :2]
    return Reference(pts, reference.spacing_m)


def waypoints_from_csv_text(text: str, spacing: float | None = None) -> Reference:
    """Parse ``x,y[,theta]`` rows (m, m, rad) as :func:`waypoint_rows_from_csv_text` does. Without
    theta, headings follow the path. ``spacing`` resamples (then given thetas are replaced by path
    headings). Raises ``TrajectoryError`` naming the line."""
    P = waypoint_rows_from_csv_text(text)
    if spacing is not None:
        return Reference(resample(P, spacing), spacing)
    if P.shape[1] == 2:
        P = np.column_stack([P, _headings(P)])
    seg = np.hypot(*np.diff(P[:, :2], axis=0).T)
    return Reference(P, float(np.mean(seg)) if len(seg) else SPACING_M)


def waypoint_rows_from_csv_text(text: str) -> np.ndarray:
    """The ``x,y[,theta]`` rows (m, m, rad) of a CSV text as given, ``(K, 2)`` or ``(K, 3)``: an optional
    non-numeric header line; blank lines and ``#`` comments are skipped; every row has the same number
    of columns. Raises ``TrajectoryError`` naming the line."""
    rows: list[list[float]] = []
    ncol = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c.strip() for c in line.split(",")]
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            if not rows and ncol is None and all(c and not _is_number(c) for c in cells):
                ncol = -1  # header seen
                continue
            raise TrajectoryError(f"line {lineno}: not numbers: {raw.strip()!r}") from None
        if len(vals) not in (2, 3):
            raise TrajectoryError(f"line {lineno}: need 2 or 3 columns (x,y[,theta]), got {len(vals)}")
        if rows and len(vals) != len(rows[0]):
            raise TrajectoryError(f"line {lineno}: {len(vals)} columns, earlier rows have {len(rows[0])}")
        if not all(math.isfinite(v) for v in vals):
            raise TrajectoryError(f"line {lineno}: non-finite value")
        rows.append(vals)
    if len(rows) < 2:
        raise TrajectoryError(f"need at least 2 waypoints, got {len(rows)}")
    return np.array(rows)


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def point_to_polyline(points_xy, reference) -> np.ndarray:
    """Distance (m) from each point ``(K, 2)`` to the reference polyline (point-to-segment)."""
    P = np.asarray(points_xy, dtype=float)[:, :2]
    R = (reference.points if isinstance(reference, Reference) else np.asarray(reference))[:, :2]
    if len(R) == 1:
        return np.hypot(*(P - R[0]).T)
    a, b = R[:-1], R[1:]
    ab = b - a
    L2 = np.maximum((ab * ab).sum(1), 1e-18)
    ap = P[:, None, :] - a[None]
    t = np.clip((ap * ab[None]).sum(2) / L2, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.sqrt(((P[:, None, :] - closest) ** 2).sum(2)).min(1)


def tracking_errors(path_xy, reference) -> tuple[float, float]:
    """(MAE, max) in metres of the actual positions ``(K, 2)`` to the reference polyline."""
    d = point_to_polyline(path_xy, reference)
    if len(d) == 0:
        return 0.0, 0.0
    return float(d.mean()), float(d.max())
