"""goal/cancel as the service answers it: a cancel the goal swallowed is repeated until it takes; a goal
still winding down when the reply goes out is listed as ``stopping`` (not as "not active"), and the
repeats never cut its retract short."""

from __future__ import annotations

import asyncio
from dataclasses import replace

from unopush.protocol import CancelReply, decode
from unopush.service import app
from unopush.service.app import ControlService
from unopush.service.config import ServiceConfig
from unopush.service.goal_run import GoalRun
from unopush.transport.aio import Latest

from tests.service.test_goal_run import GOAL, FakeAz, FakeEndpoint


class ServiceAz(FakeAz):
    """What the service's constructor asks of AsyncZenoh: slots for the newest values (never filled)
    and a liveliness token."""

    def latest(self, key, decode):
        return Latest()

    def token(self, key):
        return None


def service(tmp_path) -> ControlService:
    config = replace(ServiceConfig(), runs_dir=tmp_path / "runs", store_dir=tmp_path / "models")
    return ControlService(ServiceAz(), config)


class SwallowingEndpoint(FakeEndpoint):
    """Its acquire waits, and swallows the first cancel, as ``asyncio.wait_for`` on Python 3.11 can when
    the cancel meets a result."""

    def __init__(self):
        super().__init__()
        self.waiting = asyncio.Event()
        self.swallowed = 0

    async def acquire(self):
        self.waiting.set()
        try:
            await asyncio.sleep(60)
        except asyncio.CancelledError:
            self.swallowed += 1
            asyncio.current_task().uncancel()
        await asyncio.sleep(60)


class SlowRetractEndpoint(FakeEndpoint):
    """Its acquire waits until cancelled; its retract takes ``retract_s``."""

    def __init__(self, retract_s: float):
        super().__init__()
        self.waiting = asyncio.Event()
        self.retract_s = retract_s

    async def acquire(self):
        self.waiting.set()
        await asyncio.sleep(60)

    async def retract(self):
        await asyncio.sleep(self.retract_s)
        self.calls.append("retract done")


async def start_goal(svc: ControlService, endpoint: FakeEndpoint) -> GoalRun:
    svc.endpoint = endpoint
    svc.ctx = replace(svc.ctx, endpoint=endpoint)
    run = GoalRun(GOAL, svc.ctx)
    svc.goals[GOAL.goal_id] = run
    run.start()
    await asyncio.wait_for(endpoint.waiting.wait(), 10.0)
    return run


async def test_a_swallowed_cancel_is_repeated_until_the_goal_ends(tmp_path):
    svc = service(tmp_path)
    endpoint = SwallowingEndpoint()
    run = await start_goal(svc, endpoint)
    reply = decode(CancelReply, await svc.on_cancel(b'{"schema": 1, "goal_id": "g1"}'))
    assert endpoint.swallowed == 1
    assert reply.cancelled == ["g1"] and reply.stopping == [] and reply.reason == "", reply
    assert run.result.status == "canceled"


async def test_a_goal_still_winding_down_is_listed_as_stopping_and_its_retract_runs_to_the_end(
        tmp_path, monkeypatch):
    monkeypatch.setattr(app, "CANCEL_REPLY_WAIT_S", 0.6)
    monkeypatch.setattr(app, "CANCEL_REPEAT_S", 0.1)  # several repeats fall into the retract
    svc = service(tmp_path)
    endpoint = SlowRetractEndpoint(retract_s=1.5)
    run = await start_goal(svc, endpoint)
    reply = decode(CancelReply, await svc.on_cancel(b'{"schema": 1, "goal_id": "g1"}'))
    assert reply.cancelled == [] and reply.stopping == ["g1"] and "still stopping" in reply.reason, reply
    await asyncio.wait_for(run.done.wait(), 10.0)
    assert run.result.status == "canceled"
    assert endpoint.calls == ["stop", "retract done", "release"]  # the repeats left the retract alone
