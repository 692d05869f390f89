"""What every robot endpoint (PyBullet sim, Franka bridge) shares: the robot contract's Zenoh server
(``contract_server.RobotContractServer``: lease, commands, holder tokens, state and status), its lease
and command guard (``docs/protocol.md``, "Robot endpoint"), the default workspace and the pure path follower.
The workspace type itself is :class:`unopush.core.workspace.Workspace`."""

from unopush.endpoint.guard import DEFAULT_WORKSPACE, CommandGuard, GuardLimits, StateView, outside_reason, seq_of
from unopush.endpoint.motion import Motion, command_timed_out, polyline_length

__all__ = ["DEFAULT_WORKSPACE", "CommandGuard", "GuardLimits", "Motion", "StateView", "command_timed_out",
           "outside_reason", "polyline_length", "seq_of"]
