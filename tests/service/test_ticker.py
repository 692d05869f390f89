"""The wall-clock ticker counts the ticks the loop overran and how late each tick woke."""

from __future__ import annotations

import time

from unopush.service.ticker import WallTicker


async def test_an_overrun_is_counted_once_and_lateness_is_recorded():
    ticker = WallTicker(rate_hz=100.0)
    for _ in range(3):
        await ticker.next()
    assert ticker.overruns == 0 and ticker.lateness_ms.count == 3
    time.sleep(0.05)  # the loop's work took five periods: one resynchronisation, no burst of ticks
    first = await ticker.next()
    second = await ticker.next()
    assert ticker.overruns == 1
    assert second.time_s - first.time_s >= 0.0099  # the next slot is a full period on, not a burst
    assert ticker.lateness_ms.count == 5 and ticker.lateness_ms.last >= 0.0
    assert second.late_ms == ticker.lateness_ms.last  # each tick carries its own lateness (for its feedback)


async def test_a_pause_between_phases_is_not_an_overrun_and_each_tick_carries_its_lateness():
    ticker = WallTicker(rate_hz=20.0)
    time.sleep(0.15)  # models loaded, a GP fitted: three periods without ticks
    ticker.restart()
    ticks = [await ticker.next() for _ in range(6)]
    assert ticker.overruns == 0
    assert [round((t.time_s - ticks[0].time_s) / 0.05, 6) for t in ticks] == [0, 1, 2, 3, 4, 5]
    # how late each tick woke is measured (bench soak), not asserted: a timed test flakes on a shared machine
    assert all(t.late_ms is not None and t.late_ms >= 0.0 for t in ticks)


def test_each_phase_falls_in_step_with_the_pose_stream():
    age = {"s": 0.032}  # the newest pose arrived 32 ms ago
    ticker = WallTicker(rate_hz=20.0, pose_age_s=lambda: age["s"], pose_offset_s=0.01)
    before = time.monotonic()
    ticker.restart()
    arrival = before - 0.032
    # the first slot: 10 ms after the next arrival of a 20 Hz stream (within the few µs restart took)
    assert abs(ticker._next - (arrival + 0.05 + 0.01)) < 0.002
    age["s"] = 0.004  # a pose 4 ms old: the slot 6 ms from now, in this period
    before = time.monotonic()
    ticker.restart()
    assert abs(ticker._next - (before + 0.006)) < 0.002
    for stale in (None, 0.5):  # no pose yet, or the stream stopped: slots count from now
        age["s"] = stale
        before = time.monotonic()
        ticker.restart()
        assert before <= ticker._next <= time.monotonic()
