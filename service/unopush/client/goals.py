"""Submitting a goal and following it to its result (shared by `track` and `learn`)."""

from __future__ import annotations

import json
import queue
import sys
import time
import uuid

from unopush.client.common import EXIT_FAILED, EXIT_OK, EXIT_UNREACHABLE, Client, emit, error_of, fail
from unopush.errors import ProtocolError, TransportError
from unopush.protocol import Goal, GoalFeedback, GoalReply, GoalResult, ResultRequest, decode


def new_goal_id() -> str:
    return f"g{time.strftime('%Y%m%d-%H%M%S')}-{uuid.uuid4().hex[:6]}"


def run_goal(client: Client, goal_dict: dict, *, timeout_s: float, quiet: bool) -> int:
    args = client.args
    try:
        goal = decode(Goal, goal_dict)
    except ProtocolError as exc:
        return fail(f"invalid goal: {exc}", 2)
    events: queue.Queue = queue.Queue()
    k = client.keys
    sub_fb = client.session.declare_subscriber(k.goal_feedback(goal.goal_id),
                                               lambda s: events.put(("fb", s.payload.to_bytes())))
    sub_res = client.session.declare_subscriber(k.goal_result(goal.goal_id),
                                                lambda s: events.put(("res", s.payload.to_bytes())))
    try:
        replies = client.get(k.goal_send, goal.to_bytes(), timeout_s=5.0)
        if not replies:
            return fail(f"no service answered on {k.goal_send}", EXIT_UNREACHABLE)
        err = error_of(replies[0])
        if err:
            return fail(err)
        reply = decode(GoalReply, replies[0])
        if not reply.accepted:
            emit(args, f"goal rejected ({reply.code}): {reply.reason}",
                 {"goal_id": goal.goal_id, "status": "rejected", "code": reply.code, "reason": reply.reason})
            return EXIT_FAILED
        result = _follow(client, goal.goal_id, events, timeout_s, quiet or args.json)
    finally:
        sub_fb.undeclare()
        sub_res.undeclare()
    if result is None:
        return fail(f"no result for goal {goal.goal_id} within {timeout_s:.0f} s", EXIT_UNREACHABLE)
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
    return EXIT_OK if result.status == "succeeded" else EXIT_FAILED


def submit_and_wait(client: Client, goal_dict: dict, timeout_s: float) -> GoalResult | GoalReply:
    """Send a goal and block until its result (or return the rejection). No printing."""
    goal = decode(Goal, goal_dict)
    replies = client.get(client.keys.goal_send, goal.to_bytes(), timeout_s=5.0)
    if not replies:
        raise TransportError(f"no service answered on {client.keys.goal_send}")
    if err := error_of(replies[0]):
        raise ProtocolError(err)
    reply = decode(GoalReply, replies[0])
    if not reply.accepted:
        return reply
    request = ResultRequest(goal_id=goal.goal_id, wait=True).to_bytes()
    results = client.get(client.keys.goal_result_query, request, timeout_s=timeout_s)
    if not results:
        raise TransportError(f"no result for goal {goal.goal_id} within {timeout_s:.0f} s")
    return decode(GoalResult, results[0])


def _follow(client: Client, goal_id: str, events: queue.Queue, timeout_s: float, quiet: bool) -> GoalResult | None:
    deadline = time.monotonic() + timeout_s
    last_poll = time.monotonic()
    while time.monotonic() < deadline:
        try:
            kind, raw = events.get(timeout=0.5)
        except queue.Empty:
            kind, raw = None, None
        if kind == "res":
            return decode(GoalResult, raw)
        if kind == "fb" and not quiet:
            _progress(decode(GoalFeedback, raw))
        if time.monotonic() - last_poll > 5.0:  # the result sample may have been missed: ask
            last_poll = time.monotonic()
            for r in client.get(client.keys.goal_result_query, ResultRequest(goal_id=goal_id).to_bytes(), 2.0):
                obj = json.loads(r)
                if "status" in obj:
                    return decode(GoalResult, r)
    return None


def _progress(fb: GoalFeedback) -> None:
    width = 30
    filled = int(round(fb.progress * width))
    bar = "#" * filled + "-" * (width - filled)
    sys.stderr.write(f"\r{fb.state:<10} [{bar}] {fb.progress * 100:5.1f}%  pushes {fb.pushes:4d}  "
                     f"error {fb.error_mm:6.2f} mm  MAE {fb.mae_mm:5.2f} mm ")
    sys.stderr.flush()
