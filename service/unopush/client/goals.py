"""Submitting a goal and following it to its result (shared by `track`, `learn` and the studies).

While a goal is followed the client watches the service's liveliness token (``alive/service``): a
service that dies or freezes takes its goals with it, so the client stops waiting at once with a
:class:`~unopush.errors.TransportError` saying so, instead of waiting out its timeout.
"""

from __future__ import annotations

import json
import queue
import sys
import threading
import time
import uuid

import zenoh

from unopush.client.common import EXIT_FAILED, EXIT_OK, EXIT_UNREACHABLE, Client, emit, error_of, fail
from unopush.errors import ProtocolError, TransportError
from unopush.protocol import Goal, GoalFeedback, GoalReply, GoalResult, ResultRequest, decode

POLL_S = 5.0   # ask goal/result this often, in case the result sample was missed


def new_goal_id() -> str:
    return f"g{time.strftime('%Y%m%d-%H%M%S')}-{uuid.uuid4().hex[:6]}"


class GoalFollower:
    """Feedback and result subscriptions of one goal plus the service's liveliness, declared before
    the goal is sent (so nothing is missed); a context manager that undeclares them."""

    def __init__(self, client: Client, goal_id: str):
        self.client = client
        self.goal_id = goal_id
        self.events: queue.Queue = queue.Queue()
        self.service_gone = threading.Event()
        k = client.keys
        s = client.session
        self._entities = [
            s.declare_subscriber(k.goal_feedback(goal_id), lambda smp: self.events.put(("fb", smp.payload.to_bytes()))),
            s.declare_subscriber(k.goal_result(goal_id), lambda smp: self.events.put(("res", smp.payload.to_bytes()))),
            s.liveliness().declare_subscriber(k.alive("service"), self._on_service_token, history=True),
        ]

    def _on_service_token(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.DELETE:
            self.service_gone.set()
            self.events.put(("gone", b""))

    def __enter__(self) -> GoalFollower:
        return self

    def __exit__(self, *exc: object) -> None:
        for entity in self._entities:
            entity.undeclare()

    def send(self, goal: Goal) -> GoalReply:
        """Send the goal; its reply. TransportError if no service answers, ProtocolError for an error reply."""
        replies = self.client.get(self.client.keys.goal_send, goal.to_bytes(), timeout_s=5.0)
        if not replies:
            raise TransportError(f"no service answered on {self.client.keys.goal_send}")
        if err := error_of(replies[0]):
            raise ProtocolError(err)
        return decode(GoalReply, replies[0])

    def wait(self, timeout_s: float, quiet: bool = True) -> GoalResult | None:
        """The goal's result, None after ``timeout_s``; TransportError as soon as the service is gone."""
        deadline = time.monotonic() + timeout_s
        last_poll = time.monotonic()
        while time.monotonic() < deadline:
            try:
                kind, raw = self.events.get(timeout=0.5)
            except queue.Empty:
                kind, raw = None, None
            if kind == "res":
                return decode(GoalResult, raw)
            if kind == "fb" and not quiet:
                _progress(decode(GoalFeedback, raw))
            if self.service_gone.is_set():
                raise TransportError(f"the service went away while goal {self.goal_id} was running (its liveliness "
                                     f"token {self.client.keys.alive('service')} is gone); the goal is lost")
            if time.monotonic() - last_poll > POLL_S:  # the result sample may have been missed: ask
                last_poll = time.monotonic()
                if (result := self._poll()) is not None:
                    return result
        return None

    def _poll(self) -> GoalResult | None:
        request = ResultRequest(goal_id=self.goal_id).to_bytes()
        for raw in self.client.get(self.client.keys.goal_result_query, request, 2.0):
            if "status" in json.loads(raw):
                return decode(GoalResult, raw)
        return None


def run_goal(client: Client, goal_dict: dict, *, timeout_s: float, quiet: bool) -> int:
    """Send a goal, show its progress (unless quiet), print its result; the exit code."""
    args = client.args
    try:
        goal = decode(Goal, goal_dict)
    except ProtocolError as exc:
        return fail(f"invalid goal: {exc}", 2)
    with GoalFollower(client, goal.goal_id) as follower:
        try:
            reply = follower.send(goal)
        except TransportError as exc:
            return fail(str(exc), EXIT_UNREACHABLE)
        except ProtocolError as exc:
            return fail(str(exc))
        if not reply.accepted:
            emit(args, f"goal rejected ({reply.code}): {reply.reason}",
                 {"goal_id": goal.goal_id, "status": "rejected", "code": reply.code, "reason": reply.reason})
            return EXIT_FAILED
        result = follower.wait(timeout_s, quiet or args.json)
    if result is None:
        return fail(f"no result for goal {goal.goal_id} within {timeout_s:.0f} s", EXIT_UNREACHABLE)
    _print_result(args, result)
    return EXIT_OK if result.status == "succeeded" else EXIT_FAILED


def _print_result(args, result: GoalResult) -> None:
    data = {"goal_id": result.goal_id, "status": result.status, "mae_mm": result.mae_mm,
            "max_error_mm": result.max_error_mm, "steps": result.steps, "duration_s": round(result.duration_s, 3),
            "pose_source": result.pose_source, "record": result.record}
    if result.reason:
        data["reason"] = result.reason
    if result.model:
        data["model"] = result.model
    mae = "n/a" if result.mae_mm is None else f"{result.mae_mm:.2f} mm"
    mx = "n/a" if result.max_error_mm is None else f"{result.max_error_mm:.2f} mm"
    human = (f"goal {result.goal_id}: {result.status}" + (f" ({result.reason})" if result.reason else "") +
             f"\n  MAE {mae}, max error {mx}, {result.steps} steps, {result.duration_s:.1f} s"
             f"\n  poses from {result.pose_source or '?'}; record {result.record}")
    emit(args, human, data)


def submit_and_wait(client: Client, goal_dict: dict, timeout_s: float) -> GoalResult | GoalReply:
    """Send a goal and block until its result (or return the rejection). No printing. TransportError
    when no service answers, when the service goes away meanwhile, or after ``timeout_s``."""
    goal = decode(Goal, goal_dict)
    with GoalFollower(client, goal.goal_id) as follower:
        reply = follower.send(goal)
        if not reply.accepted:
            return reply
        result = follower.wait(timeout_s)
    if result is None:
        raise TransportError(f"no result for goal {goal.goal_id} within {timeout_s:.0f} s")
    return result


def _progress(fb: GoalFeedback) -> None:
    width = 30
    filled = int(round(fb.progress * width))
    bar = "#" * filled + "-" * (width - filled)
    sys.stderr.write(f"\r{fb.state:<10} [{bar}] {fb.progress * 100:5.1f}%  pushes {fb.pushes:4d}  "
                     f"error {fb.error_mm:6.2f} mm  MAE {fb.mae_mm:5.2f} mm ")
    sys.stderr.flush()
