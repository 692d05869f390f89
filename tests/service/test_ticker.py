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
