"""Where along the reference the object is, how far off it is, and whether it still makes progress.
Pure, no I/O; one per tracking session (``Tracker``), updated every tick.

* **Progress index** j: the nearest waypoint in the window ``[j, j + window)`` ahead (monotonic, so a
  closed reference does not jump to its end at once).
* **Error**: the object's distance to the reference polyline from ``j - 1`` to the window's end.
* **Re-anchoring**: with an error above ``reanchor_error_m`` the nearest waypoint is also searched up to
  ``reanchor_back`` waypoints behind j; j moves back to it when that waypoint is at least
  ``progress_error_m`` nearer than the reference ahead. An object knocked back along the path then
  retraces it instead of being steered at waypoints it never reached.
* **Progress**: a tick makes progress when j passes the index of the last progress, or the error falls
  ``progress_error_m`` below its lowest value since the last progress; ``ticks_without_progress``
  counts the ticks since.
"""

from __future__ import annotations

import numpy as np

from unopush.core.se2 import distance, nearest_waypoint
from unopush.core.trajectories import point_to_polyline


class Progress:
    def __init__(self, reference: np.ndarray, window: int, angle_weight: float, *, reanchor_error_m: float,
                 reanchor_back: int, progress_error_m: float):
        self.ref = np.asarray(reference, dtype=float)
        self.window = int(window)
        self.angle_weight = angle_weight
        self.reanchor_error_m = reanchor_error_m
        self.reanchor_back = int(reanchor_back)
        self.progress_error_m = progress_error_m
        self.index = 0
        self.error_m = 0.0
        self.reanchors = 0
        self.ticks_without_progress = 0
        self._mark_index = 0           # the index at the last progress
        self._mark_error = np.inf      # the lowest error since the last progress

    def _error_ahead(self, pose: np.ndarray) -> float:
        lo = max(self.index - 1, 0)
        return float(point_to_polyline(pose[None, :2], self.ref[lo:self.index + self.window])[0])

    def update(self, pose_xyt) -> None:
        """One tick: progress index (with re-anchoring), error, and the progress count."""
        pose = np.asarray(pose_xyt, dtype=float)
        j = nearest_waypoint(pose, self.ref, self.index, self.window, self.angle_weight)
        self.index = max(self.index, j)
        self.error_m = self._error_ahead(pose)
        if self.error_m > self.reanchor_error_m and self.reanchor_back > 0 and self.index > 0:
            self._reanchor(pose)
        self._count_progress()

    def _reanchor(self, pose: np.ndarray) -> None:
        lo = max(self.index - self.reanchor_back, 0)
        k = nearest_waypoint(pose, self.ref, lo, self.index - lo, self.angle_weight)
        if float(distance(pose[:2], self.ref[k, :2])) + self.progress_error_m < self.error_m:
            self.index = k
            self.error_m = self._error_ahead(pose)
            self._mark_index = min(self._mark_index, k)  # moving on from here again is progress
            self.reanchors += 1

    def _count_progress(self) -> None:
        if self.index > self._mark_index or self.error_m < self._mark_error - self.progress_error_m:
            self._mark_index, self._mark_error = self.index, self.error_m
            self.ticks_without_progress = 0
            return
        self._mark_error = min(self._mark_error, self.error_m)
        self.ticks_without_progress += 1
