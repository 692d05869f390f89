"""The tick loop's lockstep pose dropouts, with a fake endpoint, poses and session: the last pose is
reused, then the session's control is abandoned and the pusher backs off away from the object, a pose
that comes back resumes the session, and a long dropout aborts naming occlusion; a lifted pusher's
path begins where it is; the lockstep elapsed time is sim time."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from unopush.core.session import TickOutput
from unopush.errors import SafetyStop
from unopush.protocol import EeState, ObjectPose
from unopush.service.config import ServiceConfig
from unopush.service.records import RunRecord
from unopush.service.tick_loop import TickLoop
from unopush.service.ticker import Tick
from unopush.transport.aio import Latest

TICK_S = 0.05


class _Ticker:
    def __init__(self, poses: Latest, ee: Latest, pose_ticks: set[int], lifted: bool = False):
        self.poses, self.ee, self.pose_ticks, self.lifted, self.n = poses, ee, pose_ticks, lifted, 0

    async def next(self) -> Tick:
        t = self.n * TICK_S
        z = 0.12 if self.lifted else 0.02
        self.ee._set(EeState(stamp_s=t, position=[0.1, 0.0, z], velocity=[0, 0, 0], status="moving"))
        if self.n in self.pose_ticks:  # the object at the origin; the pusher 100 mm from its centre
            self.poses._set(ObjectPose(stamp_s=t, publish_wall_s=0.0, x=0.0, y=0.0, theta=0.0, source="truth"))
        tick = Tick(self.n, t, lockstep=True)
        self.n += 1
        return tick

    def done(self, tick: Tick) -> None:
        pass

    def restart(self) -> None:
        pass


class _Stepper:
    def __init__(self, done_after: int = 10**9):
        self.ticks, self.interrupts, self.done_after = 0, 0, done_after

    def tick(self, inp) -> TickOutput:
        self.ticks += 1
        done = self.ticks >= self.done_after
        return TickOutput(np.array([[0.11, 0.0]]), 0.05, "tracking", done, None, 0, 0.0, 0.0, None)

    def interrupt(self) -> None:
        self.interrupts += 1


def _loop(tmp_path, pose_ticks: set[int], lifted: bool = False) -> tuple[TickLoop, _Ticker, list]:
    config = ServiceConfig()
    config = replace(config, loop=replace(config.loop, clock="lockstep", lockstep_pose_wait_s=0.01))
    sent: list = []

    async def command(kind, points, speed, tick):
        sent.append((tick, [list(p) for p in points], speed))

    ee, poses = Latest(), Latest()
    endpoint = SimpleNamespace(state=ee, workspace=None, command=command,
                               info=SimpleNamespace(push_height_m=0.02))
    ctx = SimpleNamespace(config=config, poses=poses, endpoint=endpoint,
                          az=SimpleNamespace(put=lambda *a: None), keys=SimpleNamespace(goal_feedback=lambda g: g))
    loop = TickLoop(ctx, "g", RunRecord("g", tmp_path), "float64", stop_reason=lambda: None)
    return loop, _Ticker(poses, ee, pose_ticks, lifted), sent


async def test_a_dropout_holds_then_backs_off_then_resumes(tmp_path):
    # poses at ticks 0-1, none for 8 ticks (5 held, 3 backed off), then back from tick 10 on
    loop, ticker, sent = _loop(tmp_path, {0, 1} | set(range(10, 40)))
    stepper = _Stepper(done_after=2 + 5 + 4)
    await loop.drive(stepper, ticker, "tracking")
    assert stepper.interrupts == 1 and loop.dropout.backoffs == 1
    backed = [s for s in sent if 7 <= s[0] <= 9]
    assert [s[0] for s in backed] == [7, 8, 9]
    assert all(np.allclose(s[1], [[0.13, 0.0]]) and s[2] == 0.1 for s in backed)  # 3 cm away, travel speed
    assert stepper.ticks == 2 + 5 + 4 and loop.ticks == 14
    assert loop.lockstep_elapsed_s == pytest.approx(13 * TICK_S)  # sim time, first to last tick


async def test_a_long_dropout_aborts_naming_occlusion(tmp_path):
    loop, ticker, sent = _loop(tmp_path, {0})
    with pytest.raises(SafetyStop, match="no pose for 21 ticks with the pusher 100 mm from the object's centre: "
                                         "the tag is probably occluded"):
        await loop.drive(_Stepper(), ticker, "tracking")


async def test_a_lifted_pusher_descends_where_it_is(tmp_path):
    loop, ticker, sent = _loop(tmp_path, set(range(5)), lifted=True)
    await loop.drive(_Stepper(done_after=1), ticker, "tracking")
    assert sent[0][1] == [[0.1, 0.0], [0.11, 0.0]]
