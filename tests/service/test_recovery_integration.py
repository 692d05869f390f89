"""Run-away recovery through the whole stack (router, lockstep sim, service; true poses): object X is
knocked 50 mm off a 0.2 m line mid-run (a ``sim/reset`` of its pose, which also sends the pusher home)
and the tracker brings it back to the path; the goal succeeds instead of aborting at 30 mm."""

from __future__ import annotations

import json
import queue
import time

import pytest

from tests.service.stack import ServiceStack, goal

pytestmark = pytest.mark.integration

KNOCK_M = 0.05            # the object is moved this far to the side of the line (+y)
KNOCK_AT_PROGRESS = 0.4   # ... once this much of the line is done
BACK_ON_PATH_MM = 3.0     # "back on the path": the feedback error below this ...
BACK_WITHIN_TICKS = 500   # ... within this many ticks of the knock (25 s; measured 370: docs/algorithm.md)
LEARN_TIMEOUT_S = 300.0
TRACK_TIMEOUT_S = 400.0


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    s = ServiceStack(tmp_path_factory.mktemp("recovery")).start()
    yield s
    s.stop()


def _learn(stack: ServiceStack) -> str:
    g = goal(reference=None, models={"source": "learn", "pushes": 10, "save_as": "x-recovery"})
    assert stack.send(g)["accepted"]
    learned = stack.wait_result(g["goal_id"], LEARN_TIMEOUT_S)
    assert learned.status == "succeeded", learned.reason
    return "x-recovery"


def _knock(stack: ServiceStack, pose: list[float]) -> None:
    req = {"schema": 1, "object": "X", "pose": [pose[0], pose[1] + KNOCK_M, pose[2]]}
    replies = stack.get_json(stack.keys.sim_reset, json.dumps(req).encode(), timeout_s=10.0)
    assert replies and replies[0]["ok"], replies


def _track_and_knock(stack: ServiceStack, g: dict) -> tuple[object, list[dict], int | None]:
    """Send ``g``, knock the object once it is KNOCK_AT_PROGRESS along; the result, feedback, knock tick."""
    feedback: queue.Queue = queue.Queue()
    sub = stack.session.declare_subscriber(stack.keys.goal_feedback(g["goal_id"]),
                                           lambda s: feedback.put(json.loads(s.payload.to_bytes())))
    results = stack.results(g["goal_id"])
    seen, knocked_at = [], None
    try:
        assert stack.send(g)["accepted"]
        deadline = time.monotonic() + TRACK_TIMEOUT_S
        while results.empty() and time.monotonic() < deadline:
            try:
                fb = feedback.get(timeout=1.0)
            except queue.Empty:
                continue
            seen.append(fb)
            if knocked_at is None and fb["state"] == "tracking" and fb["progress"] >= KNOCK_AT_PROGRESS:
                _knock(stack, fb["pose"])
                knocked_at = fb["tick"]
        return results.get(timeout=5.0), seen, knocked_at
    finally:
        sub.undeclare()


def test_an_object_knocked_off_the_path_returns_and_the_goal_succeeds(stack):
    model = _learn(stack)
    stack.reset()
    g = goal(reference={"kind": "letter", "letter": "I", "height_m": 0.2},  # a 0.2 m line along +x
             models={"source": "model", "name": model}, online_update=True)
    result, seen, knocked_at = _track_and_knock(stack, g)
    assert knocked_at is not None, f"the goal ended before the knock: {result}"
    assert result.status == "succeeded", result.reason
    after = [f for f in seen if f["tick"] > knocked_at]
    assert max(f["error_mm"] for f in after) > 0.8 * KNOCK_M * 1e3  # the knock was seen
    back = [f["tick"] for f in after if f["error_mm"] < BACK_ON_PATH_MM]
    assert back and back[0] - knocked_at < BACK_WITHIN_TICKS, (knocked_at, back[:1])
    assert result.max_error_mm > 0.8 * KNOCK_M * 1e3
