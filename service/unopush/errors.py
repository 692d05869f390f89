"""The one error hierarchy of UNO Push. Third-party errors are translated at the boundary
(``raise UnoPushError(...) from exc``) so callers catch ours only."""

from __future__ import annotations


class UnoPushError(Exception):
    """Base of every error this project raises on purpose."""


class ConfigError(UnoPushError):
    """A configuration file or command-line option is invalid."""


class ProtocolError(UnoPushError):
    """A message does not follow the contract (schema, field, type, range, size)."""

    def __init__(self, reason: str, field: str | None = None):
        super().__init__(reason if field is None else f"{field}: {reason}")
        self.reason = reason
        self.field = field


class ModelError(UnoPushError):
    """A push model cannot be fitted, evaluated, saved or loaded."""


class ModelNotFound(ModelError):
    """No stored model has that name."""


class SpecError(UnoPushError):
    """An object spec is invalid; ``field`` names the offending field."""

    def __init__(self, reason: str, field: str):
        super().__init__(f"{field}: {reason}")
        self.reason = reason
        self.field = field


class TransportError(UnoPushError):
    """Zenoh could not open a session, declare an entity or reach a peer."""


class EndpointError(UnoPushError):
    """The robot endpoint refused a command or reported a fault."""


class SafetyStop(UnoPushError):
    """The pusher was stopped for safety (stale poses, lost peer, run-away)."""
