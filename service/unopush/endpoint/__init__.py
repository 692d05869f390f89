"""What every robot endpoint (PyBullet sim, Franka bridge) shares: the lease and command guard of the
robot contract (``docs/protocol.md``, "Robot endpoint"), the workspace and the pure path follower."""

from unopush.endpoint.guard import CommandGuard, GuardLimits, StateView, Workspace, seq_of
from unopush.endpoint.motion import Motion, polyline_length

__all__ = ["CommandGuard", "GuardLimits", "Motion", "StateView", "Workspace", "polyline_length", "seq_of"]
