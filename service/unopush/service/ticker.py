"""What paces the 20 Hz loop: the wall clock, or the simulator's lockstep clock.

Chosen in one place (:func:`make_ticker`) from ``LoopConfig.clock``.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Callable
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
    late_ms: float | None = None  # wall clock: how late the loop woke after the tick's slot (None in lockstep)


class Ticker(Protocol):
    """``overruns``: ticks the loop came back too late for (a whole period behind its slot);
    ``lateness_ms``: how late each tick woke after its slot (wall clock; None in lockstep)."""

    overruns: int
    lateness_ms: TimingSeries | None

    async def next(self) -> Tick: ...
    def done(self, tick: Tick) -> None: ...
    def restart(self) -> None: ...


# the last part of a wall-clock tick's wait is slept on the OS timer, not in the event loop: epoll
# rounds its timeout up to whole milliseconds (a tick woke 0.5 ms late on average, up to 1 ms), while
# time.sleep wakes within tens of microseconds. It holds the event loop for at most this long (s).
PRECISE_WAIT_S = 0.002


class WallTicker:
    """Ticks at a fixed rate of the monotonic clock; late ticks are skipped, not bunched up.

    ``pose_age_s`` (the age of the newest pose, None before the first) puts each phase's slots
    ``pose_offset_s`` after a pose arrival, so with a camera at the loop's rate every tick sees a
    pose a few ms old and wakes after the camera's render and the sidecar's detection, not during
    them (measured: docs/reliability.md, "Soak"). With a camera at another rate the phase is arbitrary,
    as without it."""

    def __init__(self, rate_hz: float, pose_age_s: Callable[[], float | None] | None = None,
                 pose_offset_s: float = 0.0):
        self.period = 1.0 / rate_hz
        self._next = time.monotonic()
        self._index = 0
        self._pose_age_s = pose_age_s
        self._pose_offset_s = pose_offset_s
        self.overruns = 0
        self.lateness_ms: TimingSeries | None = TimingSeries()

    def restart(self) -> None:
        """The loop starts (again) now, after work between phases (models, a GP fit, the wind-down):
        slots count from here (from just after the newest pose's arrival), and the pause is not an overrun."""
        now = time.monotonic()
        self._next = now
        age = None if self._pose_age_s is None else self._pose_age_s()
        if age is not None and 0.0 <= age < 2 * self.period:  # a live pose stream to fall in step with
            self._next = now - age + self._pose_offset_s
            self._next += max(0, math.ceil((now - self._next) / self.period)) * self.period

    async def next(self) -> Tick:
        now = time.monotonic()
        if self._next < now - self.period:
            self.overruns += 1
            self._next = now  # fell behind: resynchronise instead of firing a burst
        coarse_s = self._next - now - PRECISE_WAIT_S
        if coarse_s > 0.0:
            await asyncio.sleep(coarse_s)
        remaining_s = self._next - time.monotonic()
        if remaining_s > 0.0:
            time.sleep(remaining_s)  # at most PRECISE_WAIT_S on the event loop, for a wake-up on time
        late_ms = max(time.monotonic() - self._next, 0.0) * 1e3
        self.lateness_ms.add(late_ms)
        tick = Tick(self._index, self._next, lockstep=False, late_ms=late_ms)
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

    def restart(self) -> None:
        pass  # the simulator's clock waits for the loop

    def done(self, tick: Tick) -> None:
        self.az.put(self.keys.clock_ack, ClockAck(tick=tick.index, client_id=self.client_id).to_bytes())


def make_ticker(kind: str, *, az: AsyncZenoh, keys: Keys, client_id: str, rate_hz: float,
                clock: Latest[Clock] | None, timeout_s: float,
                pose_age_s: Callable[[], float | None] | None = None, pose_offset_s: float = 0.0) -> Ticker:
    if kind == "wall":
        return WallTicker(rate_hz, pose_age_s, pose_offset_s)
    if kind == "lockstep":
        if clock is None:
            raise ValueError("lockstep ticker needs the clock subscription")
        return LockstepTicker(az, keys, client_id, clock, timeout_s)
    raise ValueError(f"unknown ticker {kind!r}")


def clock_decoder(raw: bytes) -> Clock:
    return decode(Clock, raw)
