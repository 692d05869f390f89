"""Bridging short pose dropouts in lockstep (pure, no I/O): what the tick loop does on a tick whose pose
did not come (the pusher occludes the tag, perception is slow or gone).

Per consecutive tick without a pose (``LoopConfig``):

1. up to ``pose_hold_ticks``: **hold**, the session ticks on with the last pose;
2. up to ``pose_backoff_ticks`` more: **back off**, the current control is abandoned and the pusher
   moves ``pose_backoff_m`` straight away from the object's last position (at travel speed) and waits
   there, so a pusher hiding the tag uncovers it;
3. then **abort**, with a reason that tells the two causes apart by where the pusher was when the
   poses stopped: within ``occlusion_radius_m`` of the object's centre the tag is probably occluded,
   farther away perception or the simulator stalled.

A pose that comes back resets the count; the session then plans its next control afresh.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

Action = Literal["hold", "back_off", "abort"]


def backoff_target(pusher_xy, object_xy, distance_m: float) -> np.ndarray:
    """The point ``distance_m`` from the pusher straight away from the object (-x if they coincide)."""
    pusher, obj = np.asarray(pusher_xy, dtype=float), np.asarray(object_xy, dtype=float)
    away = pusher - obj
    n = float(np.hypot(*away))
    direction = away / n if n > 1e-9 else np.array([-1.0, 0.0])
    return pusher + direction * distance_m


class PoseDropout:
    def __init__(self, hold_ticks: int, backoff_ticks: int, backoff_m: float, occlusion_radius_m: float):
        self.hold_ticks = int(hold_ticks)
        self.backoff_ticks = int(backoff_ticks)
        self.backoff_m = backoff_m
        self.occlusion_radius_m = occlusion_radius_m
        self.missed = 0
        self.gap_m = 0.0                      # pusher to the object's centre when the poses stopped
        self.target: np.ndarray | None = None  # where the pusher backs off to
        self.backoffs = 0                     # dropouts that needed a back-off

    def seen(self) -> None:
        """A tick with its pose."""
        self.missed = 0
        self.target = None

    def miss(self, pusher_xy, object_xy) -> Action:
        """A tick without its pose; ``object_xy`` the last one's position."""
        self.missed += 1
        if self.missed == 1:
            self.gap_m = float(np.hypot(*(np.asarray(pusher_xy, dtype=float) - np.asarray(object_xy, dtype=float))))
        if self.missed <= self.hold_ticks:
            return "hold"
        if self.missed <= self.hold_ticks + self.backoff_ticks:
            if self.target is None:
                self.target = backoff_target(pusher_xy, object_xy, self.backoff_m)
                self.backoffs += 1
            return "back_off"
        return "abort"

    def reason(self) -> str:
        gap_mm = self.gap_m * 1e3
        if self.gap_m <= self.occlusion_radius_m:
            return (f"no pose for {self.missed} ticks with the pusher {gap_mm:.0f} mm from the object's centre: "
                    "the tag is probably occluded")
        return (f"no pose for {self.missed} lockstep ticks with the pusher {gap_mm:.0f} mm from the object "
                "(perception or sim stalled)")
