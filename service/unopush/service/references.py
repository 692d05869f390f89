"""Goal reference specs (protocol) → reference trajectories (core), anchored and checked."""

from __future__ import annotations

import numpy as np

from unopush.core import trajectories
from unopush.protocol import Goal


def build_reference(goal: Goal, object_pose_xyt: np.ndarray) -> trajectories.Reference:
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
        xy = np.asarray([p[:2] for p in spec.points], dtype=float)
        ref = trajectories.Reference(trajectories.resample(xy, trajectories.SPACING_M), trajectories.SPACING_M)
    if goal.resolved_anchor() == "object":
        ref = trajectories.anchor_at(ref, np.asarray(object_pose_xyt, dtype=float))
    return ref


def outside_workspace(ref: trajectories.Reference,
                      workspace: tuple[tuple[float, float], tuple[float, float]] | None,
                      margin_m: float) -> str | None:
    """A reason if any waypoint lies closer than ``margin_m`` to the workspace edge, else None."""
    if workspace is None:
        return None
    (x0, x1), (y0, y1) = workspace
    xy = np.asarray(ref.points)[:, :2]
    for axis, (lo, hi) in ((0, (x0, x1)), (1, (y0, y1))):
        vals = xy[:, axis]
        if vals.min() < lo + margin_m or vals.max() > hi - margin_m:
            name = "xy"[axis]
            return (f"reference leaves the workspace on {name}: spans [{vals.min():.3f}, {vals.max():.3f}] m, "
                    f"allowed [{lo + margin_m:.3f}, {hi - margin_m:.3f}] m")
    return None
