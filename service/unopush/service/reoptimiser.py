"""Re-optimising the GP hyper-parameters during tracking, off the loop, adopted at a fixed tick.

The 20 Hz online updates refit with fixed hyper-parameters; every ``every`` online updates this
re-optimises them on a snapshot of the models and data set in a worker thread. It lives on the
event-loop side: the tick loop asks :meth:`Reoptimiser.take` before each tick and hands the models
it returns into that tick, where the tracker adopts them (refitted on its current data set).

The adoption tick does not depend on how fast the fit was in lockstep: the fit started after tick
``n`` is adopted by tick ``n + REOPTIMISE_ADOPT_TICKS``, which waits for it. On the wall clock it is
adopted by the first tick from then on at which the fit is done. A fit that raised is logged and
counted (``failed``, and the service counter ``reoptimise_failures``), never adopted.
"""

from __future__ import annotations

import asyncio
import logging

from unopush.core.gp import PushModels
from unopush.core.session import Tracker

log = logging.getLogger(__name__)

# re-optimised hyper-parameters are adopted this many ticks after the re-optimisation starts
# (in lockstep the loop waits for it then, so a run does not depend on how fast the fit was)
REOPTIMISE_ADOPT_TICKS = 10


class Reoptimiser:
    def __init__(self, every: int, goal_id: str, counters: dict[str, int] | None = None):
        self.every = every
        self.goal_id = goal_id
        self.counters = {} if counters is None else counters  # the service's, counted live
        self.started = 0     # re-optimisations started (one per ``every`` online updates)
        self.adopted = 0     # fits handed to the tracker
        self.failed = 0      # fits that raised
        self._fit: asyncio.Task[PushModels] | None = None
        self._due_tick = 0

    def maybe_start(self, tracker: Tracker, ticks: int) -> None:
        """After a tick (``ticks`` done so far): start a fit when ``every`` more online updates have
        happened and none is running."""
        if self.every <= 0:
            return
        due = tracker.pushes_done // self.every
        if due > self.started and self._fit is None:
            self.started = due
            self._due_tick = ticks + REOPTIMISE_ADOPT_TICKS
            snapshot, dataset = tracker.models.copy(), tracker.dataset.copy()
            self._fit = asyncio.ensure_future(asyncio.to_thread(lambda: snapshot.fit(dataset, optimise=True)))

    async def take(self, ticks: int, lockstep: bool) -> PushModels | None:
        """Before a tick (``ticks`` done so far): the re-optimised models the tick adopts, or None."""
        fit = self._fit
        if fit is None or ticks < self._due_tick:
            return None
        if lockstep:
            await asyncio.wait({fit})  # adopt at a fixed tick, so runs repeat
        if not fit.done():
            return None
        self._fit = None
        exc = fit.exception()
        if exc is not None:
            self._count_failure()
            log.warning("goal %s: re-optimising the GP hyper-parameters failed (%s: %s); keeping the current ones",
                        self.goal_id, type(exc).__name__, exc)
            return None
        self.adopted += 1
        self.counters["reoptimisations"] = self.counters.get("reoptimisations", 0) + 1
        return fit.result()

    def close(self) -> None:
        """At the end of tracking: a fit still running is not adopted; its failure is still logged."""
        fit, self._fit = self._fit, None
        if fit is not None:
            fit.add_done_callback(self._log_late_failure)

    def _log_late_failure(self, fit: asyncio.Future) -> None:
        if not fit.cancelled() and fit.exception() is not None:
            self._count_failure()
            log.warning("goal %s: a re-optimisation still running at the end of tracking failed: %s",
                        self.goal_id, fit.exception())

    def _count_failure(self) -> None:
        self.failed += 1
        self.counters["reoptimise_failures"] = self.counters.get("reoptimise_failures", 0) + 1
