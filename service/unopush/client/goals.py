"""Building goals (the ``unopush.protocol.Goal`` a client sends), shared by the CLI and the Python API."""

from __future__ import annotations

import time
import uuid
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from unopush.protocol import CircleRef, Goal, GoalReply, GoalResult, LetterRef, SquareRef, WaypointsRef, decode

if TYPE_CHECKING:
    from unopush.client.api import UnoPushClient

Reference = CircleRef | SquareRef | LetterRef | WaypointsRef


def new_goal_id() -> str:
    return f"g{time.strftime('%Y%m%d-%H%M%S')}-{uuid.uuid4().hex[:6]}"


def tracking_goal(reference: Reference | Mapping[str, Any], *, model: str | None = None, learn_pushes: int = 10,
                  save_as: str | None = None, online_update: bool = True, horizon: int = 20, samples: int = 50,
                  seed: int = 0, speed_mps: float = 0.05, anchor: str | None = None,
                  max_duration_s: float | None = None, goal_id: str | None = None,
                  client_id: str = "python") -> Goal:
    """A tracking goal: follow ``reference`` with the stored ``model``, or learn from ``learn_pushes``
    random pushes first. Raises ProtocolError naming the field when a value is out of range."""
    ref = reference.to_dict() if isinstance(reference, Reference) else dict(reference)
    models: dict[str, Any] = {"source": "model", "name": model} if model else {"source": "learn",
                                                                                "pushes": learn_pushes}
    if save_as:
        models["save_as"] = save_as
    goal: dict[str, Any] = {"schema": 1, "goal_id": goal_id or new_goal_id(), "client_id": client_id,
                            "reference": ref, "models": models, "online_update": online_update,
                            "mpc": {"horizon": horizon, "samples": samples, "seed": seed}, "speed_mps": speed_mps}
    if anchor is not None:
        goal["anchor"] = anchor
    if max_duration_s is not None:
        goal["max_duration_s"] = max_duration_s
    return decode(Goal, goal)


def learning_goal(save_as: str, *, pushes: int = 10, seed: int = 0, goal_id: str | None = None,
                  client_id: str = "python") -> Goal:
    """A learn-only goal: ``pushes`` random pushes on the object in front of the robot, models stored as ``save_as``."""
    return decode(Goal, {"schema": 1, "goal_id": goal_id or new_goal_id(), "client_id": client_id,
                         "reference": None, "models": {"source": "learn", "pushes": pushes, "save_as": save_as},
                         "mpc": {"seed": seed}})


def submit_and_wait(client: UnoPushClient, goal: Goal | Mapping[str, Any], timeout_s: float) -> GoalResult | GoalReply:
    """Send a goal and block until its result, or return the rejection (no printing)."""
    from unopush.errors import GoalRejected

    try:
        handle = client.submit(goal)
    except GoalRejected as exc:
        goal_id = goal.goal_id if isinstance(goal, Goal) else str(goal.get("goal_id", ""))
        return GoalReply(goal_id=goal_id, accepted=False, code=exc.code, reason=exc.reason)
    return handle.wait(timeout_s)
