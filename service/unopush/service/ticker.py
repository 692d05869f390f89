"""What paces the 20 Hz loop: the wall clock, or the simulator's lockstep clock.

Chosen in one place (:func:`make_ticker`) from ``LoopConfig.clock``.
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass
from typing import Protocol

from unopush.errors import SafetyStop
from unopush.protocol import Clock, ClockAck, Keys, decode
from unopush.service.timing import TimingSeries
from unopush.transport.aio import AsyncZenoh, Latest


@dataclass(frozen=True)
class Tick:
    index: int
    time_s: float          # wall time (monotonic) or sim time
    lockstep: bool


class Ticker(Protocol):
    """``overruns``: ticks the loop came back too late for (a whole period behind its slot);
    ``lateness_ms``: how late each tick woke after its slot (wall clock; None in lockstep)."""

    overruns: int
    lateness_ms: TimingSeries | None

    async def next(self) -> Tick: ...
    def done(self, tick: Tick) -> None: ...


class WallTicker:
    """Ticks at a fixed rate of the monotonic clock; late ticks are skipped, not bunched up."""

    def __init__(self, rate_hz: float):
        self.period = 1.0 / rate_hz
        self._next = time.monotonic()
        self._index = 0
        self.overruns = 0
        self.lateness_ms: TimingSeries | None = TimingSeries()

    async def next(self) -> Tick:
        now = time.monotonic()
        if self._next < now - self.period:
            self.overruns += 1
            self._next = now  # fell behind: resynchronise instead of firing a burst
        await asyncio.sleep(max(0.0, self._next - now))
        self.lateness_ms.add(max(time.monotonic() - self._next, 0.0) * 1e3)
        tick = Tick(self._index, self._next, lockstep=False)
        self._next += self.period
        self._index += 1
        return tick

    def done(self, tick: Tick) -> None:
        pass


class LockstepTicker:
    """Ticks when the simulator publishes its clock; ``done`` acknowledges the tick so it advances."""

    def __init__(self, az: AsyncZenoh, keys: Keys, client_id: str, clock: Latest[Clock], timeout_s: float):
        self.az = az
        self.keys = keys
        self.client_id = client_id
        self.clock = clock
        self.timeout_s = timeout_s
        self._last = -1
        self.overruns = 0  # sim time waits for the loop: a lockstep tick is never late
        self.lateness_ms: TimingSeries | None = None

    async def next(self) -> Tick:
        last = self._last
        clock = await self.clock.wait_for(lambda c: c.tick > last, self.timeout_s)
        if clock is None:
            raise SafetyStop(f"no lockstep clock tick for {self.timeout_s:.1f} s (simulator gone?)")
        self._last = clock.tick
        return Tick(clock.tick, clock.sim_time_s, lockstep=True)

    def done(self, tick: Tick) -> None:
        self.az.put(self.keys.clock_ack, ClockAck(tick=tick.index, client_id=self.client_id).to_bytes())


def make_ticker(kind: str, *, az: AsyncZenoh, keys: Keys, client_id: str, rate_hz: float,
                clock: Latest[Clock] | None, timeout_s: float) -> Ticker:
    if kind == "wall":
        return WallTicker(rate_hz)
    if kind == "lockstep":
        if clock is None:
            raise ValueError("lockstep ticker needs the clock subscription")
        return LockstepTicker(az, keys, client_id, clock, timeout_s)
    raise ValueError(f"unknown ticker {kind!r}")


def clock_decoder(raw: bytes) -> Clock:
    return decode(Clock, raw)
