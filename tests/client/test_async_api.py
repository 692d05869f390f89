"""unopush.AsyncClient against the real stack (router, lockstep sim with true poses, service): learn
from a few pushes while iterating the feedback, list and load the model, track a short line (a typed
reference, the analytic model) with feedback, cancel a goal through its handle — all without blocking the event loop."""

from __future__ import annotations

import asyncio

import pytest
import unopush
from unopush.errors import GoalNotActive, GoalRejected
from unopush.protocol import GoalFeedback, GoalResult
from unopush_sim.spec import builtin_spec_data

from tests.service.stack import ServiceStack

pytestmark = pytest.mark.integration

PUSHES = 2  # the fewest a goal may ask for: the test is about the API, not the model
SHORT_LINE = unopush.Waypoints([[0.0, 0.0], [0.02, 0.0], [0.04, 0.0]])


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    s = ServiceStack(tmp_path_factory.mktemp("async-api")).start()
    yield s
    s.stop()


def client_of(stack: ServiceStack) -> unopush.AsyncClient:
    return unopush.AsyncClient(stack.endpoint, prefix=stack.keys.prefix, environ={})


async def beats_while(task: asyncio.Task) -> int:
    """How often the loop ran a 50 ms timer while ``task`` ran: a blocked loop would run it ~never."""
    beats = 0
    while not task.done():
        await asyncio.sleep(0.05)
        beats += 1
    return beats


async def learn_and_load(stack: ServiceStack) -> None:
    async with client_of(stack) as client:
        assert "service" in await client.status()
        handle = await client.submit({"schema": 1, "goal_id": "async-learn", "reference": None,
                                      "models": {"source": "learn", "pushes": PUSHES, "save_as": "async-x"}})
        seen = [fb async for fb in handle.feedback()]
        result = await handle.result(timeout_s=60.0)
        assert result.status == "succeeded", result
        assert seen and all(isinstance(f, GoalFeedback) for f in seen) and {f.state for f in seen} == {"exploring"}
        assert "async-x" in [m.name for m in await client.models()]
        assert (await client.model("async-x")).summary.pushes == PUSHES


async def track_with_feedback(stack: ServiceStack) -> None:
    """The analytic model of the sim's own object: a short line tracks in seconds, nothing learned."""
    async with client_of(stack) as client:
        await asyncio.to_thread(stack.reset)
        goal = {"schema": 1, "goal_id": "async-track", "reference": SHORT_LINE.to_dict(), "anchor": "object",
                "models": {"source": "analytic", "spec": builtin_spec_data(stack.object_name)}}
        handle = await client.submit(goal)
        tracked: list[GoalFeedback] = []
        waiting = asyncio.create_task(handle.wait(timeout_s=60.0, on_feedback=tracked.append))
        beats = await beats_while(waiting)
        result = waiting.result()
        assert isinstance(result, GoalResult) and result.status == "succeeded", result
        assert tracked and tracked[-1].goal_id == "async-track" and tracked[-1].state == "tracking"
        assert beats >= 5, "the event loop was blocked while the goal ran"


async def cancel_a_goal(stack: ServiceStack) -> None:
    async with client_of(stack) as client:
        with pytest.raises(GoalRejected) as refused:
            await client.send_goal(unopush.Circle(0.1), model="no-such-model")
        assert refused.value.code == "unknown_model"
        handle = await client.submit({"schema": 1, "goal_id": "async-cancel", "reference": None,
                                      "models": {"source": "learn", "pushes": 10, "save_as": "never"}})
        assert await handle.cancel() == ["async-cancel"]
        result = await handle.result(timeout_s=30.0)
        assert result.status == "canceled"
        with pytest.raises(GoalNotActive):
            await client.cancel("async-cancel")


def test_learn_iterating_the_feedback_then_list_and_load_the_model(stack):
    asyncio.run(learn_and_load(stack))


def test_track_with_feedback_without_blocking_the_loop(stack):
    asyncio.run(track_with_feedback(stack))


def test_a_goal_is_cancelled_through_its_handle(stack):
    asyncio.run(cancel_a_goal(stack))
