"""AsyncGoalHandle without a stack: messages posted from another thread (as Zenoh's callbacks post
them) come out of ``feedback()`` in order, the iteration ends with the result, and a lost service
ends both with TransportError."""

from __future__ import annotations

import asyncio
import threading
from types import SimpleNamespace

import pytest
import zenoh
from unopush.client.async_api import AsyncGoalHandle
from unopush.errors import GoalTimeout, TransportError
from unopush.protocol import Goal, GoalFeedback, GoalResult, Keys


def feedback(tick: int) -> bytes:
    return GoalFeedback(goal_id="g1", state="tracking", tick=tick, pushes=0, progress=0.5, error_mm=1.0,
                        mae_mm=1.0, pose=[0.0, 0.0, 0.0], compute_ms=1.0).to_bytes()


async def still_running(goal_id: str) -> None:
    return None  # the service's answer to a result query while the goal runs


def handle_on(loop: asyncio.AbstractEventLoop) -> AsyncGoalHandle:
    client = SimpleNamespace(sync=SimpleNamespace(keys=Keys("uno/t")), result=still_running)
    goal = Goal.model_validate({"schema": 1, "goal_id": "g1", "reference": None,
                                "models": {"source": "learn", "save_as": "m"}})
    return AsyncGoalHandle(client, goal, loop)


def from_a_thread(*calls) -> None:
    def run():
        for fn, *args in calls:
            fn(*args)
    worker = threading.Thread(target=run)
    worker.start()
    worker.join()


async def feedback_then_result() -> tuple[list[int], GoalResult]:
    handle = handle_on(asyncio.get_running_loop())
    post = handle._loop.call_soon_threadsafe
    result = GoalResult(goal_id="g1", status="succeeded").to_bytes()
    from_a_thread(*[(post, handle._on_feedback, feedback(k)) for k in range(3)], (post, handle._on_result, result))
    ticks = [fb.tick async for fb in handle.feedback()]
    return ticks, await handle.result(timeout_s=1.0)


def test_feedback_posted_from_another_thread_comes_out_in_order_then_the_result():
    ticks, result = asyncio.run(feedback_then_result())
    assert ticks == [0, 1, 2] and result.status == "succeeded"


async def lost_service() -> None:
    handle = handle_on(asyncio.get_running_loop())
    from_a_thread((handle._loop.call_soon_threadsafe, handle._on_service_gone))
    with pytest.raises(TransportError, match="went away"):
        [fb async for fb in handle.feedback()]
    with pytest.raises(TransportError):
        await handle.result()


def test_a_lost_service_ends_the_feedback_and_the_result_with_transport_error():
    asyncio.run(lost_service())


def token(kind) -> SimpleNamespace:
    return SimpleNamespace(kind=kind)


async def token_flicker(monkeypatch, back: bool) -> str:
    """The service's token goes; it comes back within the grace (a dropped link reconnecting) or not."""
    monkeypatch.setattr("unopush.client.async_api.SERVICE_GONE_GRACE_S", 0.2)
    handle = handle_on(asyncio.get_running_loop())
    calls = [(handle._on_service_token, token(zenoh.SampleKind.DELETE))]
    if back:
        calls.append((handle._on_service_token, token(zenoh.SampleKind.PUT)))
    from_a_thread(*calls)
    await asyncio.sleep(0.5)
    if back:
        from_a_thread((handle._loop.call_soon_threadsafe, handle._on_result,
                       GoalResult(goal_id="g1", status="succeeded").to_bytes()))
    try:
        return (await handle.result(timeout_s=1.0)).status
    except TransportError as exc:
        return str(exc)


def test_a_token_back_within_the_grace_keeps_the_goal(monkeypatch):
    assert asyncio.run(token_flicker(monkeypatch, back=True)) == "succeeded"


def test_a_token_gone_past_the_grace_loses_the_goal(monkeypatch):
    assert "went away" in asyncio.run(token_flicker(monkeypatch, back=False))


async def no_result_in_time() -> None:
    handle = handle_on(asyncio.get_running_loop())
    with pytest.raises(GoalTimeout):
        await handle.result(timeout_s=0.05)
    assert not handle.done


def test_no_result_within_the_timeout_is_goal_timeout_and_leaves_the_goal():
    asyncio.run(no_result_in_time())
