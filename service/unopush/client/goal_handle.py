"""Following one submitted goal: its feedback, its result, cancelling it.

While a goal is followed the handle watches the service's liveliness token (``alive/service``): a
service that dies or freezes takes its goals with it, so :meth:`GoalHandle.wait` stops with a
``TransportError`` saying so, instead of waiting out its timeout. It waits
:data:`SERVICE_GONE_GRACE_S` for the token to come back first: a link to the router that drops for a
moment (a stalled machine lets its lease run out) takes the token away and brings it back on
reconnection, and the goal ran on meanwhile."""

from __future__ import annotations

import json
import logging
import queue
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import zenoh

from unopush.errors import GoalTimeout, ProtocolError, TransportError, UnoPushError
from unopush.protocol import Goal, GoalFeedback, GoalResult, ResultRequest, decode

if TYPE_CHECKING:
    from unopush.client.api import UnoPushClient

log = logging.getLogger(__name__)
FeedbackCallback = Callable[[GoalFeedback], None]
POLL_EVERY_S = 5.0     # ask for the result this often, in case its sample was missed
WAKE_EVERY_S = 0.2     # how long the waiting thread sleeps at most (Ctrl-C is seen at once anyway)
SERVICE_GONE_GRACE_S = 3.0  # a service token gone this long means the service is (a reconnection is quicker)


class GoalHandle:
    """A goal the service accepted (or is about to): subscribed to its feedback and result before sending.

    ``on_feedback`` runs in the thread that calls :meth:`wait`, never on a Zenoh thread; ``feedback``
    is the newest message."""

    def __init__(self, client: UnoPushClient, goal: Goal, on_feedback: FeedbackCallback | None = None):
        self.client = client
        self.goal = goal
        self.goal_id = goal.goal_id
        self.on_feedback = on_feedback
        self.feedback: GoalFeedback | None = None
        self.result: GoalResult | None = None
        self._events: queue.Queue[tuple[str, bytes]] = queue.Queue()
        keys, session = client.keys, client.session
        self._subscribers = [
            session.declare_subscriber(keys.goal_feedback(self.goal_id),
                                       lambda s: self._events.put(("fb", s.payload.to_bytes()))),
            session.declare_subscriber(keys.goal_result(self.goal_id),
                                       lambda s: self._events.put(("res", s.payload.to_bytes()))),
        ]
        self.service_gone = threading.Event()
        self._token_lost_at: float | None = None  # monotonic time the token went, None while it is there
        self._subscribers.append(session.liveliness().declare_subscriber(keys.alive("service"),
                                                                         self._on_service_token, history=True))

    def _on_service_token(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.DELETE:
            self._token_lost_at = time.monotonic()
            self._events.put(("gone", b""))
        else:
            self._token_lost_at = None  # back: the link had dropped for a moment

    def _service_gone_for_good(self) -> bool:
        lost_at = self._token_lost_at
        if lost_at is not None and time.monotonic() - lost_at >= SERVICE_GONE_GRACE_S:
            self.service_gone.set()
        return self.service_gone.is_set()

    def wait(self, timeout_s: float | None = None) -> GoalResult:
        """Block until the result (calling ``on_feedback`` meanwhile); GoalTimeout after ``timeout_s``."""
        if self.result is not None:
            return self.result
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        next_poll = time.monotonic() + POLL_EVERY_S
        while deadline is None or time.monotonic() < deadline:
            try:
                kind, raw = self._events.get(timeout=WAKE_EVERY_S)
            except queue.Empty:
                kind, raw = "", b""
            if kind == "res":
                return self._finish(decode(GoalResult, raw))
            if kind == "fb":
                self._on_feedback(raw)
            if self._service_gone_for_good():
                raise TransportError(f"the service went away while goal {self.goal_id} was running (its liveliness "
                                     f"token {self.client.keys.alive('service')} is gone); the goal is lost")
            if time.monotonic() >= next_poll:
                next_poll = time.monotonic() + POLL_EVERY_S
                if (polled := self._poll()) is not None:
                    return self._finish(polled)
        raise GoalTimeout(self.goal_id, timeout_s or 0.0)

    def cancel(self) -> list[str]:
        """Ask the service to cancel this goal (GoalNotActive if it already ended)."""
        return self.client.cancel(self.goal_id)

    def cancel_quietly(self, wait_s: float = 15.0) -> GoalResult | None:
        """Cancel and wait up to ``wait_s`` for the result; never raises (for Ctrl-C paths)."""
        try:
            self.result = self.client.cancel_and_wait(self.goal_id, wait_s) or self.result
        except (UnoPushError, KeyboardInterrupt) as exc:
            log.warning("cancelling goal %s: %s", self.goal_id, exc)
        return self.result

    def close(self) -> None:
        undeclare_all(self._subscribers)
        self._subscribers = []

    def __enter__(self) -> GoalHandle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _finish(self, result: GoalResult) -> GoalResult:
        self.result = result
        self.close()
        return result

    def _on_feedback(self, raw: bytes) -> None:
        try:
            self.feedback = decode(GoalFeedback, raw)
        except ProtocolError as exc:
            log.debug("feedback of goal %s does not follow the contract: %s", self.goal_id, exc)
            return
        if self.on_feedback is not None:
            self.on_feedback(self.feedback)

    def _poll(self) -> GoalResult | None:
        request = ResultRequest(goal_id=self.goal_id).to_bytes()
        for raw in self.client.query(self.client.keys.goal_result_query, request, 2.0):
            if "status" in json.loads(raw):
                return decode(GoalResult, raw)
        return None


def undeclare_all(entities) -> None:
    """Undeclare Zenoh subscribers (best effort: the session may be closed already; nothing is left to
    release then)."""
    for entity in entities:
        try:
            entity.undeclare()
        except Exception:  # noqa: BLE001 - see the docstring
            pass
