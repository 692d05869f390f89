"""The wall-clock tick loop sends path commands without waiting for their replies and checks each reply
on a later tick; lockstep waits for every reply."""

from __future__ import annotations

import asyncio

import pytest
from unopush.errors import EndpointError
from unopush.protocol import EeCommandReply
from unopush.service.command_pipeline import CommandPipeline
from unopush.service.endpoint import SentCommand


class ScriptedEndpoint:
    """Hands out commands whose replies the test releases (accepted, refused, or none)."""

    def __init__(self) -> None:
        self.sent: list[tuple[int, asyncio.Future]] = []
        self.awaited = 0

    def send(self, kind, points, speed_mps, tick) -> SentCommand:
        fut = asyncio.get_running_loop().create_future()
        seq = len(self.sent)
        self.sent.append((seq, fut))
        return SentCommand(seq, kind, fut)

    async def command(self, kind, points, speed_mps, tick) -> EeCommandReply:
        self.awaited += 1
        return await self.send(kind, points, speed_mps, tick).reply()

    def answer(self, i: int, accepted: bool | None = True, reason: str = "") -> None:
        """None: the query ended without a reply."""
        seq, fut = self.sent[i]
        reply = EeCommandReply(seq=seq, accepted=bool(accepted), reason=reason).to_bytes()
        fut.set_result([] if accepted is None else [reply])


async def test_the_wall_clock_sends_without_waiting_and_checks_replies_later():
    endpoint = ScriptedEndpoint()
    pipeline = CommandPipeline(endpoint)
    await asyncio.wait_for(pipeline.path([[0, 0]], 0.05, 1, lockstep=False), 0.5)  # no reply yet: not waited for
    await pipeline.path([[0, 0]], 0.05, 2, lockstep=False)
    assert len(endpoint.sent) == 2 and pipeline.in_flight == 2 and endpoint.awaited == 0
    endpoint.answer(0)
    await pipeline.path([[0, 0]], 0.05, 3, lockstep=False)
    assert pipeline.in_flight == 2  # the answered one is checked and gone
    endpoint.answer(1, accepted=False, reason="out of the workspace")
    with pytest.raises(EndpointError, match="out of the workspace"):
        await pipeline.path([[0, 0]], 0.05, 4, lockstep=False)
    assert len(endpoint.sent) == 3  # a refusal ends the goal before anything else is sent


async def test_an_unanswered_command_ends_the_goal_on_the_next_tick():
    endpoint = ScriptedEndpoint()
    pipeline = CommandPipeline(endpoint)
    await pipeline.path([[0, 0]], 0.05, 1, lockstep=False)
    endpoint.answer(0, accepted=None)  # the query ended without a reply (timeout)
    with pytest.raises(EndpointError, match="did not answer"):
        pipeline.check()


async def test_lockstep_waits_for_every_reply_and_forget_drops_what_is_in_flight():
    endpoint = ScriptedEndpoint()
    pipeline = CommandPipeline(endpoint)
    task = asyncio.create_task(pipeline.path([[0, 0]], 0.05, 1, lockstep=True))
    await asyncio.sleep(0.01)
    assert not task.done() and endpoint.awaited == 1
    endpoint.answer(0)
    await asyncio.wait_for(task, 1.0)
    await pipeline.path([[0, 0]], 0.05, 2, lockstep=False)
    pipeline.forget()
    assert pipeline.in_flight == 0
