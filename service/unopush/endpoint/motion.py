"""The pusher's Cartesian motion: a 3D polyline followed at constant speed (pure Python, no I/O).

A ``path`` command at push height starts from wherever the tip is; while retracted ("safe") the tip
first travels lifted to points[0], descends, then follows the polyline.

The command timeout (moving too long without a new command: stop) guards a client that streams
paths and died; a ``safe`` retract is the last command a client sends by design, so it is exempt
(:func:`command_timed_out`), else the timeout would cut every retract short."""

from __future__ import annotations

import numpy as np


class Motion:
    def __init__(self, push_height_m: float, lift_m: float, start_xyz: np.ndarray):
        self.push_h = push_height_m
        self.lift_h = push_height_m + lift_m
        self.pos = np.asarray(start_xyz, dtype=float).copy()
        self.vel = np.zeros(3)
        self.waypoints: list[np.ndarray] = []
        self.speed = 0.0
        self.status = "idle"       # idle | moving | done | stopped | fault
        self.reason = ""
        self.command_seq: int | None = None
        self.kind: str | None = None  # of the latest motion: "path" or "safe"

    @property
    def moving(self) -> bool:
        return self.status == "moving"

    @property
    def retracted(self) -> bool:
        return self.pos[2] > self.push_h + 1e-6

    def teleport(self, xyz: np.ndarray) -> None:
        self.pos = np.asarray(xyz, dtype=float).copy()
        self.vel[:] = 0
        self.waypoints = []
        self.status, self.reason, self.command_seq = "idle", "", None

    def path(self, points: list[list[float]], speed: float, seq: int) -> None:
        wps = []
        p0 = points[0]
        if self.retracted:
            wps.append(np.array([p0[0], p0[1], self.pos[2]]))
        wps += [np.array([q[0], q[1], self.push_h]) for q in points]
        self._go(wps, speed, seq, "path")

    def safe(self, speed: float, seq: int) -> None:
        self._go([np.array([self.pos[0], self.pos[1], self.lift_h])], speed, seq, "safe")

    def stop(self, reason: str = "", seq: int | None = None) -> None:
        self.waypoints = []
        self.vel[:] = 0
        self.status, self.reason = "stopped", reason
        if seq is not None:
            self.command_seq = seq

    def _go(self, wps: list[np.ndarray], speed: float, seq: int, kind: str) -> None:
        self.waypoints, self.speed, self.command_seq, self.kind = wps, speed, seq, kind
        self.status, self.reason = "moving", ""

    def advance(self, dt: float) -> np.ndarray:
        """Advance by one step of ``dt``; return the new tip target."""
        if self.status != "moving":
            self.vel[:] = 0
            return self.pos
        budget = self.speed * dt
        start = self.pos.copy()
        while self.waypoints and budget > 0:
            d = self.waypoints[0] - self.pos
            dist = float(np.linalg.norm(d))
            if dist <= budget:
                self.pos = self.waypoints.pop(0).copy()
                budget -= dist
            else:
                self.pos = self.pos + d * (budget / dist)
                budget = 0.0
        self.vel = (self.pos - start) / dt
        if not self.waypoints:
            self.status = "done"
        return self.pos


def command_timed_out(motion: Motion, active: bool, idle_s: float, timeout_s: float) -> bool:
    """Whether the command timeout stops ``motion`` now: it is ``active`` (moving, or for the Franka
    bridge still streaming), no command came for more than ``timeout_s`` (``idle_s`` so far; a
    timeout of 0 is off), and it is not a ``safe`` retract."""
    return active and timeout_s > 0 and idle_s > timeout_s and motion.kind != "safe"


def polyline_length(points: list[list[float]], start_xy: tuple[float, float] | None = None) -> float:
    pts = np.asarray(([list(start_xy)] if start_xy is not None else []) + [list(q) for q in points], dtype=float)
    if len(pts) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
