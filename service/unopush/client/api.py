"""The Python client of the UNO Push service (docs/client.md).

    import unopush

    with unopush.Client("tcp/127.0.0.1:7447") as client:
        client.learn("cylinder-x", pushes=10)
        result = client.track(unopush.Circle(0.15), model="cylinder-x", on_feedback=print)
        print(result.status, result.mae_mm)

Connection options are read as the command line reads them: the arguments, then ``UNOPUSH_CONNECT``,
``UNOPUSH_PREFIX`` and ``ZENOH_CONFIG``, then the defaults. Every reply is a typed message of
``unopush.protocol``; failures raise the project's errors (``unopush.errors``): ``TransportError``
(no router), ``NoAnswer`` (no service under the prefix), ``GoalRejected``, ``GoalTimeout``,
``GoalNotActive``, ``ServiceRefused``, ``ProtocolError``. ``unopush.AsyncClient``
(``unopush.client.async_api``) is the same over asyncio.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Mapping, Sequence
from typing import Any

import zenoh

from unopush.client.goal_handle import FeedbackCallback, GoalHandle
from unopush.client.goals import Reference, learning_goal, tracking_goal
from unopush.client.options import ENV_PREFIX, environment
from unopush.errors import GoalNotActive, GoalRejected, NoAnswer, ProtocolError, ServiceRefused, TransportError
from unopush.protocol import (
    DEFAULT_PREFIX,
    CancelReply,
    CancelRequest,
    ComponentStatus,
    ErrorReply,
    Goal,
    GoalReply,
    GoalResult,
    Keys,
    ModelIndex,
    ModelRemoveReply,
    ModelReply,
    ModelRequest,
    ModelSummary,
    ResultRequest,
    decode,
)
from unopush.transport.session import ZenohConfig, explain, open_session

log = logging.getLogger(__name__)
QUERY_TIMEOUT_S = 5.0
CANCEL_TIMEOUT_S = 8.0        # the service waits up to 5 s for the goal to stop before it answers
CANCEL_AND_WAIT_S = 15.0      # cancel_and_wait: the whole budget, cancels repeated
RESULT_AFTER_CANCEL_S = 2.0   # a cancelled goal's result is there at once; if not, the cancel was missed
MAX_MODEL_BYTES = 64 * 1024 * 1024


class UnoPushClient:
    """One Zenoh session to one robot's service; a context manager (``open`` / ``close``).

    ``connect``: endpoint(s) such as ``"tcp/127.0.0.1:7447"``; ``zenoh``: any further Zenoh options
    (mode, listen, config file, ``cfg`` inserts); ``prefix``: the robot's key prefix."""

    def __init__(self, connect: str | Sequence[str] | None = None, *, prefix: str | None = None,
                 zenoh_options: ZenohConfig | None = None, client_id: str = "python",
                 environ: Mapping[str, str] | None = None):
        env = os.environ if environ is None else environ
        explicit = ZenohConfig(connect=connect or None).over(zenoh_options or ZenohConfig())
        self.zenoh = explicit.over(environment(env))
        self.prefix = prefix or env.get(ENV_PREFIX) or DEFAULT_PREFIX
        self.keys = Keys(self.prefix)
        self.client_id = client_id
        self._session: zenoh.Session | None = None

    # -- session ---------------------------------------------------------------------------------------
    def open(self) -> UnoPushClient:
        """Open the session (TransportError if no router can be reached, ConfigError for bad options)."""
        if self._session is None:
            self._session = open_session(self.zenoh)
        return self

    def close(self) -> None:
        if self._session is not None:
            self._session.close()
            self._session = None

    def __enter__(self) -> UnoPushClient:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def session(self) -> zenoh.Session:
        if self._session is None:
            raise TransportError("the client is not open (use it in a `with` block or call open())")
        return self._session

    def query(self, key: str, payload: bytes | None = None, timeout_s: float = QUERY_TIMEOUT_S) -> list[bytes]:
        """Every OK reply payload of a Zenoh query on ``key`` (the raw level under the typed calls)."""
        try:
            replies = self.session.get(key, payload=payload, timeout=timeout_s)
            return [r.ok.payload.to_bytes() for r in replies if r.ok is not None]
        except Exception as exc:  # ZError
            raise TransportError(f"query on {key} failed: {explain(exc)}") from exc

    def ask(self, key: str, payload: bytes | None = None, timeout_s: float = QUERY_TIMEOUT_S) -> bytes:
        """The first reply on ``key``; NoAnswer if none, ServiceRefused if it is an ErrorReply."""
        replies = self.query(key, payload, timeout_s)
        if not replies:
            raise NoAnswer(f"nothing answered on {key} within {timeout_s:g} s (is the service running "
                           f"under the prefix {self.prefix}?)")
        refused = error_reply(replies[0])
        if refused is not None:
            raise ServiceRefused(refused.error, refused.field)
        return replies[0]

    # -- status and models -----------------------------------------------------------------------------
    def status(self, timeout_s: float = 2.0) -> dict[str, ComponentStatus]:
        """The status of every process that answers under the prefix, by component name."""
        out: dict[str, ComponentStatus] = {}
        for raw in self.query(self.keys.status_all, timeout_s=timeout_s):
            try:
                st = decode(ComponentStatus, raw)
            except ProtocolError as exc:
                log.warning("a status reply does not follow the contract: %s", exc)
                continue
            out[st.component] = st
        return out

    def models(self) -> list[ModelSummary]:
        return list(decode(ModelIndex, self.ask(self.keys.models_index)).models)

    def model(self, name: str) -> ModelReply:
        """A stored model: its summary and the serialised models."""
        raw = self.ask(self.keys.model(name), ModelRequest(name=name).to_bytes())
        return decode(ModelReply, raw, max_bytes=MAX_MODEL_BYTES)

    def remove_model(self, name: str) -> ModelRemoveReply:
        return decode(ModelRemoveReply, self.ask(self.keys.models_remove, ModelRequest(name=name).to_bytes()))

    # -- goals -----------------------------------------------------------------------------------------
    def submit(self, goal: Goal | Mapping[str, Any], on_feedback: FeedbackCallback | None = None) -> GoalHandle:
        """Send a goal; the handle follows it (``wait``, ``cancel``). GoalRejected if the service refuses it."""
        goal = as_goal(goal)
        handle = GoalHandle(self, goal, on_feedback)
        try:
            self.send(goal)
        except BaseException:
            handle.close()
            raise
        return handle

    def send(self, goal: Goal) -> GoalReply:
        """Send a goal whose feedback and result are subscribed already (a handle's); GoalRejected if refused."""
        reply = decode(GoalReply, self.ask(self.keys.goal_send, goal.to_bytes()))
        if not reply.accepted:
            raise GoalRejected(goal.goal_id, reply.code, reply.reason)
        return reply

    def run(self, goal: Goal, on_feedback: FeedbackCallback | None, timeout_s: float) -> GoalResult:
        """Submit and wait; Ctrl-C (KeyboardInterrupt) cancels the goal before it propagates."""
        handle = self.submit(goal, on_feedback)
        try:
            return handle.wait(timeout_s)
        except KeyboardInterrupt:
            handle.cancel_quietly()
            raise
        finally:
            handle.close()

    def track(self, reference: Reference | Mapping[str, Any], *, model: str | None = None,
              on_feedback: FeedbackCallback | None = None, timeout_s: float = 900.0, **options: Any) -> GoalResult:
        """Track ``reference`` (e.g. ``CircleRef(radius_m=0.15)``) with the stored ``model``, or learn first.

        ``options`` are those of :func:`unopush.client.goals.tracking_goal` (``learn_pushes``,
        ``save_as``, ``online_update``, ``horizon``, ``samples``, ``seed``, ``speed_mps``, ``anchor``,
        ``max_duration_s``, ``goal_id``). The result's ``status`` says whether it succeeded."""
        goal = tracking_goal(reference, model=model, client_id=self.client_id, **options)
        return self.run(goal, on_feedback, timeout_s)

    def learn(self, save_as: str, *, pushes: int = 10, seed: int = 0, on_feedback: FeedbackCallback | None = None,
              timeout_s: float = 600.0, goal_id: str | None = None) -> GoalResult:
        """Learn models from ``pushes`` random pushes on the object in front of the robot; store them as ``save_as``."""
        goal = learning_goal(save_as, pushes=pushes, seed=seed, goal_id=goal_id, client_id=self.client_id)
        return self.run(goal, on_feedback, timeout_s)

    def cancel(self, goal_id: str | None = None, timeout_s: float = CANCEL_TIMEOUT_S) -> list[str]:
        """Cancel one goal (or every active goal); the ids cancelled, those still winding down included
        (their results follow). GoalNotActive if there was none."""
        raw = self.ask(self.keys.goal_cancel, CancelRequest(goal_id=goal_id).to_bytes(), timeout_s)
        reply = decode(CancelReply, raw)
        if not reply.cancelled and not reply.stopping:
            raise GoalNotActive(goal_id)
        return [*reply.cancelled, *reply.stopping]

    def cancel_and_wait(self, goal_id: str, timeout_s: float = CANCEL_AND_WAIT_S) -> GoalResult | None:
        """Cancel a goal and wait up to ``timeout_s`` for its result (None if none came).

        The cancel is repeated while the goal still runs: the service can miss one (a cancel that
        meets a pose arriving in the same loop iteration, Python 3.11's ``asyncio.wait_for``)."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self.cancel(goal_id, timeout_s=max(min(CANCEL_TIMEOUT_S, deadline - time.monotonic()), 0.5))
            except GoalNotActive:
                pass  # it ended meanwhile (or was never accepted): its result says which
            except NoAnswer:
                return None
            wait_s = min(RESULT_AFTER_CANCEL_S, deadline - time.monotonic())
            try:
                return self.result(goal_id, wait=True, timeout_s=max(wait_s, 0.5))
            except NoAnswer:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                time.sleep(min(0.2, remaining))  # never spin on a reply that comes back at once

    def result(self, goal_id: str, *, wait: bool = False, timeout_s: float = QUERY_TIMEOUT_S) -> GoalResult | None:
        """The result of a goal, None while it runs (``wait``: block until it ends, up to ``timeout_s``)."""
        raw = self.ask(self.keys.goal_result_query, ResultRequest(goal_id=goal_id, wait=wait).to_bytes(), timeout_s)
        return decode(GoalResult, raw) if "status" in json.loads(raw) else None


Client = UnoPushClient  # the name ``unopush.Client`` exports


def as_goal(goal: Goal | Mapping[str, Any]) -> Goal:
    """A goal as given, or validated from a dict (ProtocolError naming the field)."""
    return goal if isinstance(goal, Goal) else decode(Goal, dict(goal))


def error_reply(raw: bytes) -> ErrorReply | None:
    """The ErrorReply if a reply is one, else None (a reply that is not JSON counts as one)."""
    try:
        obj = json.loads(raw)
    except ValueError:
        return ErrorReply(error="reply is not JSON")
    if isinstance(obj, dict) and "error" in obj and set(obj) <= set(ErrorReply.model_fields) | {"schema"}:
        return ErrorReply(error=str(obj["error"])[:1000], field=obj.get("field"))
    return None


def client_from_args(args: Any, client_id: str = "cli") -> UnoPushClient:
    """A client with the Zenoh options and prefix of parsed command-line options (``unopush.client.options``)."""
    from unopush.client.options import prefix_of, zenoh_config

    return UnoPushClient(prefix=prefix_of(args), zenoh_options=zenoh_config(args), client_id=client_id)
