"""A goal's task never dies outside its error handling: whatever fails — before the first command, in
the wind-down, or a cancel before the task ran — the goal ends with a published result and a reason,
and its record messages are released once the record is written."""

from __future__ import annotations

import asyncio
from dataclasses import replace

import pytest
from unopush.errors import EndpointError
from unopush.protocol import Goal, GoalResult, Keys, MpcParams, decode
from unopush.service.config import ServiceConfig
from unopush.service.context import GoalContext, Peers
from unopush.service.goal_run import UNANSWERED_RELEASE_S, GoalRun


class FakeAz:
    def __init__(self):
        self.puts: list[tuple[str, bytes]] = []

    def put(self, key: str, payload: bytes) -> None:
        self.puts.append((key, payload))


class FakeEndpoint:
    """Records the calls; ``fail`` maps a call name to the exception it raises."""

    workspace = None
    info = None

    def __init__(self, stop_answered: bool = True, **fail: BaseException):
        self.fail = fail
        self.stop_answered = stop_answered
        self.calls: list[str] = []

    async def _call(self, name: str):
        self.calls.append(name)
        if name in self.fail:
            raise self.fail[name]

    async def acquire(self):
        await self._call("acquire")

    async def stop(self) -> bool:
        await self._call("stop")
        return self.stop_answered

    async def retract(self):
        await self._call("retract")
        return None

    async def release(self, timeout_s: float = 1.0):
        self.release_timeout_s = timeout_s
        await self._call("release")

    def recent_latencies(self, n: int) -> list[float]:
        return []


def context(tmp_path, endpoint: FakeEndpoint, make_ticker=lambda: None) -> GoalContext:
    config = replace(ServiceConfig(), runs_dir=tmp_path / "runs", store_dir=tmp_path / "models")
    return GoalContext(az=FakeAz(), keys=Keys("uno/t"), config=config, endpoint=endpoint, poses=None, store=None,
                       peers=Peers(), make_ticker=make_ticker, counters={})


GOAL = Goal.model_validate({"schema": 1, "goal_id": "g1", "reference": None,
                            "models": {"source": "learn", "pushes": 10, "save_as": "m"}})


async def finish(run: GoalRun) -> GoalResult:
    await asyncio.wait_for(run.start(), 10.0)
    assert run.done.is_set() and run.result is not None
    key, payload = run.ctx.az.puts[-1]
    assert key == run.ctx.keys.goal_result("g1")
    published = decode(GoalResult, payload)
    assert published == run.result and run.state == published.status
    return published


async def test_a_seed_numpy_refuses_aborts_the_goal_with_the_reason(tmp_path):
    goal = GOAL.model_copy(update={"mpc": MpcParams.model_construct(horizon=20, samples=50, seed=-1)})
    endpoint = FakeEndpoint()
    result = await finish(GoalRun(goal, context(tmp_path, endpoint)))
    assert result.status == "aborted" and "ValueError" in result.reason
    assert endpoint.calls == ["stop", "retract", "release"]  # wound down all the same


async def test_a_failure_before_the_first_command_aborts_the_goal(tmp_path):
    def broken_ticker():
        raise RuntimeError("no clock")

    result = await finish(GoalRun(GOAL, context(tmp_path, FakeEndpoint(), broken_ticker)))
    assert result.status == "aborted" and result.reason == "internal error: RuntimeError: no clock"
    assert result.record is not None


async def test_failures_and_a_cancel_in_the_wind_down_do_not_keep_the_result_back(tmp_path):
    endpoint = FakeEndpoint(acquire=EndpointError("lease refused: held by other"), stop=RuntimeError("link down"),
                            retract=asyncio.CancelledError(), release=OSError("gone"))
    result = await finish(GoalRun(GOAL, context(tmp_path, endpoint)))
    assert result.status == "aborted" and result.reason == "lease refused: held by other"
    assert endpoint.calls == ["acquire", "stop", "retract", "release"]


async def test_no_retract_after_an_unanswered_stop_but_the_lease_is_released(tmp_path):
    endpoint = FakeEndpoint(stop_answered=False, acquire=EndpointError("the endpoint did not answer"))
    result = await finish(GoalRun(GOAL, context(tmp_path, endpoint)))
    assert result.status == "aborted"
    assert endpoint.calls == ["acquire", "stop", "release"]  # a frozen endpoint: no 1 s wait for a retract
    assert endpoint.release_timeout_s == UNANSWERED_RELEASE_S  # nor for the release


async def test_an_answered_stop_keeps_the_release_wait(tmp_path):
    endpoint = FakeEndpoint(acquire=EndpointError("lease refused"))
    await finish(GoalRun(GOAL, context(tmp_path, endpoint)))
    assert endpoint.release_timeout_s == 1.0


async def test_a_huge_reason_is_cut_so_the_result_validates(tmp_path):
    result = await finish(GoalRun(GOAL, context(tmp_path, FakeEndpoint(acquire=RuntimeError("x" * 10_000)))))
    assert result.status == "aborted" and len(result.reason) <= 1000


async def test_a_goal_cancelled_before_its_task_ran_still_ends_canceled(tmp_path):
    run = GoalRun(GOAL, context(tmp_path, FakeEndpoint()))
    task = run.start()
    run.cancel()  # before the task's first step: its body never runs
    with pytest.raises(asyncio.CancelledError):
        await task
    assert not run.done.is_set()
    run.settle_unexpected(None)  # what the service's done callback does
    assert run.done.is_set() and run.state == "canceled" and run.result.status == "canceled"


async def test_record_messages_are_released_after_the_record_is_written(tmp_path):
    run = GoalRun(GOAL, context(tmp_path, FakeEndpoint(acquire=EndpointError("no endpoint"))))
    run.record.actual_xy.extend([(0.0, 0.0)] * 1000)
    result = await finish(run)
    assert (tmp_path / "runs" / "g1" / "run.mcap").stat().st_size > 0 and result.record == str(run.record.folder)
    assert run.record.messages == [] and run.record.actual_xy == [] and run.record.reference_xy is None
    assert not run.record.writing


class StuckEndpoint(FakeEndpoint):
    """Its acquire never returns: the goal waits there until it is cancelled."""

    def __init__(self):
        super().__init__()
        self.waiting = asyncio.Event()

    async def acquire(self):
        self.waiting.set()
        await asyncio.sleep(60)


async def test_a_cancel_names_who_canceled(tmp_path):
    from unopush.service.goal_run import SERVICE_SHUTDOWN

    reasons = []
    for reason in (None, SERVICE_SHUTDOWN):
        endpoint = StuckEndpoint()
        run = GoalRun(GOAL, context(tmp_path / str(len(reasons)), endpoint))
        task = run.start()
        await asyncio.wait_for(endpoint.waiting.wait(), 10.0)
        run.cancel() if reason is None else run.cancel(reason)
        await asyncio.wait_for(task, 10.0)
        assert run.result.status == "canceled"
        reasons.append(run.result.reason)
    assert reasons == ["canceled by a client", SERVICE_SHUTDOWN]
