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


class EndpointUnanswered(EndpointError):
    """The robot endpoint did not answer a command within its timeout (frozen, gone, or cut off)."""


class SafetyStop(UnoPushError):
    """The pusher was stopped for safety (stale poses, lost peer, run-away)."""


class NoAnswer(TransportError):
    """A query reached the router but nothing answered it in time (no service under that prefix?)."""


class ServiceRefused(UnoPushError):
    """The service answered a request with an error (an ErrorReply); ``field`` names the culprit."""

    def __init__(self, reason: str, field: str | None = None):
        super().__init__(reason if field is None else f"{field}: {reason}")
        self.reason = reason
        self.field = field


class GoalRejected(UnoPushError):
    """The service refused a goal; ``code`` is the GoalReply code (busy, invalid, unknown_model, ...)."""

    def __init__(self, goal_id: str, code: str, reason: str):
        super().__init__(f"goal {goal_id} rejected ({code}): {reason}")
        self.goal_id = goal_id
        self.code = code
        self.reason = reason


class GoalTimeout(UnoPushError, TimeoutError):
    """No result of an accepted goal arrived within the caller's timeout (the goal may still run)."""

    def __init__(self, goal_id: str, timeout_s: float):
        super().__init__(f"no result for goal {goal_id} within {timeout_s:.0f} s")
        self.goal_id = goal_id
        self.timeout_s = timeout_s


class GoalNotActive(UnoPushError):
    """A cancel found no active goal of that id (or no active goal at all)."""

    def __init__(self, goal_id: str | None):
        super().__init__("no active goal" if goal_id is None else f"no active goal {goal_id!r}")
        self.goal_id = goal_id
