"""Goal reference specs (protocol) → reference trajectories (core), anchored and checked.

A waypoint list is bounded (each coordinate within ``MAX_COORDINATE_M``, the whole polyline at most
``MAX_REFERENCE_LENGTH_M`` long) before it is resampled, so a hostile goal cannot ask for petabytes of
waypoints; building one can still take a while for 20 000 waypoints, so the service calls
:func:`build_reference` in a worker thread.
"""

from __future__ import annotations

import numpy as np

from unopush.core import trajectories
from unopush.core.placement import place_inside
from unopush.core.workspace import GOAL_MARGIN_M, Workspace
from unopush.protocol import Goal


def build_reference(goal: Goal, object_pose_xyt: np.ndarray,
                    workspace: Workspace | None = None) -> trajectories.Reference:
    """The goal's reference in the table frame: as given (``table``), starting at the object's pose
    (``object``: moved and turned, so its first heading lies along the object's), shifted to start at the
    object's position with its directions kept (``object_position``), or (``auto``) anchored at the
    object, then turned about it to keep the largest margin to the workspace edge, shifted only if no
    turn fits it (``unopush.core.placement``; without a known workspace ``auto`` is ``object``)."""
    spec = goal.reference
    if spec is None:
        raise ValueError("goal has no reference")
    if spec.kind == "circle":
        ref = trajectories.circle(spec.radius_m, clockwise=spec.clockwise)
    elif spec.kind == "square":
        ref = trajectories.square(spec.side_m)
    elif spec.kind == "letter":
        ref = trajectories.letter(spec.letter, height=spec.height_m)
    else:
        ref = _waypoints(spec.points)
    pose = np.asarray(object_pose_xyt, dtype=float)
    anchor = goal.resolved_anchor()
    if anchor == "object_position":
        ref = trajectories.translate_to(ref, pose[:2])
    if anchor in ("object", "auto"):
        ref = trajectories.anchor_at(ref, pose)
    if anchor == "auto" and workspace is not None:
        ref = place_inside(ref, workspace, pose[:2])
    return ref


def _waypoints(points: list[list[float]]) -> trajectories.Reference:
    """A waypoint list resampled at the default spacing: headings along the path, or the given ones
    when every waypoint has a theta (a list with some thetas only is refused: which would be meant?)."""
    with_theta = sum(len(p) == 3 for p in points)
    if with_theta not in (0, len(points)):
        raise trajectories.TrajectoryError(f"{with_theta} of {len(points)} waypoints have a theta: "
                                           "give it for every waypoint or for none")
    xy = np.asarray([p[:2] for p in points], dtype=float)
    trajectories.check_polyline(xy)
    spacing = trajectories.SPACING_M
    if with_theta:
        return trajectories.Reference(trajectories.resample_poses(np.asarray(points, dtype=float), spacing), spacing)
    return trajectories.Reference(trajectories.resample(xy, spacing), spacing)


def outside_workspace(ref: trajectories.Reference, workspace: Workspace | None,
                      margin_m: float = GOAL_MARGIN_M) -> str | None:
    """A reason if any waypoint lies closer than ``margin_m`` to the workspace edge (on it is fine),
    else None; None too when no workspace is known."""
    if workspace is None:
        return None
    allowed = workspace.inset(margin_m)
    xy = np.asarray(ref.points)[:, :2]
    for axis, (lo, hi) in enumerate(allowed.bounds):
        vals = xy[:, axis]
        if vals.min() < lo or vals.max() > hi:
            name = "xy"[axis]
            return (f"reference leaves the workspace on {name}: spans [{vals.min():.3f}, {vals.max():.3f}] m, "
                    f"allowed [{lo:.3f}, {hi:.3f}] m")
    if not allowed.is_rectangle:
        outside = ~allowed.contains_points(xy)
        if outside.any():
            x, y = xy[int(np.argmax(outside))]
            return f"reference leaves the workspace: waypoint ({x:.3f}, {y:.3f}) m is outside the allowed polygon"
    return None
