"""Running one goal from the command line (`track`, `learn`): submit, show feedback, print the result.

Ctrl-C cancels the goal over ``goal/cancel``, waits briefly for its result and exits 130 without a
traceback; a second Ctrl-C while cancelling exits at once. ``--feedback`` streams every feedback
message as one JSON line on stdout and the result (JSON) last; ``--detach`` sends the goal, prints its
id and leaves it running.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from unopush.client.api import UnoPushClient
from unopush.client.common import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, Output
from unopush.client.progress import ProgressPrinter
from unopush.errors import UnoPushError
from unopush.protocol import Goal, GoalResult

CANCEL_WAIT_S = 15.0  # after Ctrl-C: how long to cancel and wait for the goal's result


def add_follow_options(p: argparse.ArgumentParser) -> None:
    """``--feedback`` / ``--detach`` of the goal commands (``track``, ``learn``)."""
    follow = p.add_mutually_exclusive_group()
    follow.add_argument("--feedback", action="store_true",
                        help="stream every feedback message as one JSON line on stdout (NDJSON), the result last")
    follow.add_argument("--detach", action="store_true",
                        help="send the goal, print its id and exit 0; it runs on (`unopush cancel ID` stops it)")


def follow_goal(client: UnoPushClient, goal: Goal, out: Output, args: argparse.Namespace, timeout_s: float) -> int:
    """Run ``goal`` as the options say: detached, streaming NDJSON feedback, or with progress."""
    if getattr(args, "detach", False):
        client.send(goal)  # GoalRejected if refused: the caller prints it
        print(json.dumps({"goal_id": goal.goal_id, "status": "accepted"}) if out.as_json else goal.goal_id,
              flush=True)
        return EXIT_OK
    return run_goal(client, goal, out, timeout_s=timeout_s, quiet=args.quiet,
                    feedback=getattr(args, "feedback", False))


def run_goal(client: UnoPushClient, goal: Goal, out: Output, *, timeout_s: float, quiet: bool = False,
             feedback: bool = False) -> int:
    total = goal.models.pushes if goal.models.source == "learn" else None
    if feedback:
        progress = ProgressPrinter(total, "ndjson", stream=sys.stdout)
    else:
        progress = None if quiet else ProgressPrinter(total, "json" if out.as_json else "auto")
    try:
        handle = client.submit(goal, progress)
        try:
            result = handle.wait(timeout_s)
        finally:
            handle.close()
    except KeyboardInterrupt:
        if progress is not None:
            progress.close()
        return interrupted(client, goal.goal_id, out)
    finally:
        if progress is not None:
            progress.close()
    out.result(result_text(result), result_data(result))
    return EXIT_OK if result.status == "succeeded" else EXIT_FAILED


def interrupted(client: UnoPushClient, goal_id: str, out: Output) -> int:
    """Cancel ``goal_id`` after Ctrl-C and report what became of it; always EXIT_INTERRUPTED."""
    print(f"interrupted: cancelling goal {goal_id} ...", file=sys.stderr, flush=True)
    result: GoalResult | None = None
    try:
        result = client.cancel_and_wait(goal_id, CANCEL_WAIT_S)
    except KeyboardInterrupt:
        pass  # a second Ctrl-C: leave at once
    except UnoPushError as exc:
        print(f"interrupted: {exc}", file=sys.stderr, flush=True)
    status = result.status if result is not None else "unknown"
    extra: dict[str, Any] = {"goal_id": goal_id, "status": status}
    if result is not None:
        extra["result"] = result_data(result)
    if not out.as_json and result is not None:
        print(result_text(result), file=sys.stderr, flush=True)
    return out.error(f"interrupted; goal {goal_id} {status}", "interrupted", EXIT_INTERRUPTED, **extra)


def result_data(result: GoalResult) -> dict[str, Any]:
    data: dict[str, Any] = {"goal_id": result.goal_id, "status": result.status, "mae_mm": result.mae_mm,
                            "max_error_mm": result.max_error_mm, "steps": result.steps,
                            "duration_s": round(result.duration_s, 3), "pose_source": result.pose_source,
                            "record": result.record}
    if result.reason:
        data["reason"] = result.reason
    if result.model:
        data["model"] = result.model
    return data


def result_text(result: GoalResult) -> str:
    mae = "n/a" if result.mae_mm is None else f"{result.mae_mm:.2f} mm"
    mx = "n/a" if result.max_error_mm is None else f"{result.max_error_mm:.2f} mm"
    return (f"goal {result.goal_id}: {result.status}" + (f" ({result.reason})" if result.reason else "") +
            f"\n  MAE {mae}, max error {mx}, {result.steps} steps, {result.duration_s:.1f} s"
            f"\n  poses from {result.pose_source or '?'}; record {result.record}")
