"""Zenoh → Foxglove: the stack's messages re-logged, as they arrive, on the channels of the run
records (``unopush.service.record_channels``), for a live sink such as foxglove-sdk's WebSocket server.

What the network carries is what the live view shows: the object pose (``object/pose``), the pusher
(``ee/state``), every goal's feedback and result (``goal/*/feedback``, ``goal/*/result``) and the
workspace of the robot endpoint (its 1 Hz status). The reference and the commanded paths do not
travel over Zenoh (they stay in the service): only the run record has them.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

from unopush.errors import ProtocolError
from unopush.protocol import ComponentStatus, EeState, GoalFeedback, GoalResult, Keys, Message, ObjectPose, decode
from unopush.service.record_channels import RunChannels

log = logging.getLogger(__name__)


class LiveBridge:
    """Subscribes to the stack's keys on ``session`` and logs every message on ``channels``. Zenoh calls
    back on its own threads, so one lock keeps the channels' state (pusher position, paths) whole."""

    def __init__(self, session, keys: Keys, channels: RunChannels):
        self.session = session
        self.keys = keys
        self.channels = channels
        self.goal_id: str | None = None
        self.counts: dict[str, int] = {}
        self._lock = threading.Lock()
        self._subscribers: list[Any] = []

    def start(self) -> LiveBridge:
        routes: list[tuple[str, type[Message], Callable[[Any, int], None]]] = [
            (self.keys.object_pose, ObjectPose, lambda m, t: self.channels.pose(m.to_dict(), t)),
            (self.keys.ee_state, EeState, lambda m, t: self.channels.ee_state(m.to_dict(), t)),
            (self.keys.goal_feedback("*"), GoalFeedback, self._feedback),
            (self.keys.goal_result("*"), GoalResult, lambda m, t: self.channels.result(m.to_dict(), t)),
            (self.keys.status_all, ComponentStatus, self._status),
        ]
        for key, model, handle in routes:
            self._subscribers.append(self.session.declare_subscriber(key, self._callback(model, handle)))
        return self

    def tick(self) -> None:
        """The slow part, about once a second: the object path so far (the whole path, one message)."""
        with self._lock:
            self.channels.object_path(time.time_ns())

    def close(self) -> None:
        for sub in self._subscribers:
            sub.undeclare()
        self._subscribers = []

    def _callback(self, model: type[Message], handle: Callable[[Any, int], None]):
        name = model.__name__

        def on_sample(sample) -> None:
            try:
                message = decode(model, sample.payload.to_bytes())
            except ProtocolError as exc:  # a malformed message is skipped, not the live view
                log.debug("skipped a %s on %s: %s", name, sample.key_expr, exc)
                return
            with self._lock:
                self.counts[name] = self.counts.get(name, 0) + 1
                try:
                    handle(message, time.time_ns())
                except Exception:  # noqa: BLE001 - a Zenoh callback must not raise
                    log.exception("could not log a %s", name)

        return on_sample

    def _feedback(self, feedback: GoalFeedback, t_ns: int) -> None:
        if feedback.goal_id != self.goal_id:  # a new goal: its path starts empty
            self.goal_id = feedback.goal_id
            self.channels.paths = {}
        self.channels.feedback(feedback.to_dict(), t_ns)

    def _status(self, status: ComponentStatus, t_ns: int) -> None:
        if status.endpoint is not None:  # the robot endpoint's heartbeat: its workspace (late viewers see it)
            self.channels.workspace(status.endpoint.workspace.vertices, t_ns)
