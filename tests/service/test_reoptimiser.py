"""The loop-side re-optimiser: when a fit starts, at which tick it is adopted, and failures."""

from __future__ import annotations

import asyncio
import logging
import threading

import pytest
from unopush.service.reoptimiser import REOPTIMISE_ADOPT_TICKS, Reoptimiser


class FitFails(RuntimeError):
    pass


class FakeModels:
    """A model whose re-optimisation waits for ``release`` (a slow fit) and may raise."""

    def __init__(self, fail: bool = False):
        self.release = threading.Event()
        self.fail = fail
        self.fitted_on = None

    def copy(self) -> FakeModels:
        return self

    def fit(self, dataset, optimise: bool):
        assert optimise
        self.release.wait(5.0)
        if self.fail:
            raise FitFails("singular kernel")
        self.fitted_on = dataset
        return self


class FakeTracker:
    def __init__(self, models: FakeModels, pushes_done: int):
        self.models = models
        self.pushes_done = pushes_done
        self.dataset = ["snapshot"]


async def settle(reopt: Reoptimiser) -> None:
    await asyncio.wait({reopt._fit})


async def test_lockstep_adopts_exactly_at_the_due_tick_waiting_for_a_slow_fit():
    counters: dict[str, int] = {}
    models = FakeModels()
    reopt = Reoptimiser(10, "g", counters)
    reopt.maybe_start(FakeTracker(models, pushes_done=9), ticks=3)
    assert reopt._fit is None  # fewer than 10 online updates
    reopt.maybe_start(FakeTracker(models, pushes_done=10), ticks=5)
    due = 5 + REOPTIMISE_ADOPT_TICKS
    assert await reopt.take(due - 1, lockstep=True) is None  # not due yet, even once done
    threading.Timer(0.2, models.release.set).start()
    adopted = await reopt.take(due, lockstep=True)  # waits for the fit
    assert adopted is models and models.fitted_on == ["snapshot"]
    assert (reopt.adopted, reopt.failed, counters) == (1, 0, {"reoptimisations": 1})
    assert await reopt.take(due + 1, lockstep=True) is None  # adopted once


async def test_wall_clock_adopts_at_the_first_due_tick_at_which_the_fit_is_done():
    models = FakeModels()
    reopt = Reoptimiser(10, "g")
    reopt.maybe_start(FakeTracker(models, pushes_done=10), ticks=0)
    assert await reopt.take(REOPTIMISE_ADOPT_TICKS, lockstep=False) is None  # due but still fitting
    reopt.maybe_start(FakeTracker(models, pushes_done=20), ticks=1)
    assert reopt.started == 1  # no second fit while one runs
    models.release.set()
    await settle(reopt)
    assert await reopt.take(REOPTIMISE_ADOPT_TICKS + 1, lockstep=False) is models
    reopt.maybe_start(FakeTracker(models, pushes_done=20), ticks=12)
    assert reopt.started == 2 and reopt._due_tick == 12 + REOPTIMISE_ADOPT_TICKS


@pytest.mark.parametrize("lockstep", [True, False])
async def test_a_failed_fit_is_logged_counted_and_not_adopted(caplog, lockstep):
    counters: dict[str, int] = {}
    models = FakeModels(fail=True)
    models.release.set()
    reopt = Reoptimiser(10, "g7", counters)
    reopt.maybe_start(FakeTracker(models, pushes_done=10), ticks=0)
    await settle(reopt)
    with caplog.at_level(logging.WARNING, logger="unopush.service.reoptimiser"):
        assert await reopt.take(REOPTIMISE_ADOPT_TICKS, lockstep=lockstep) is None
    assert (reopt.adopted, reopt.failed, counters) == (0, 1, {"reoptimise_failures": 1})
    assert "goal g7" in caplog.text and "FitFails: singular kernel" in caplog.text
    reopt.maybe_start(FakeTracker(models, pushes_done=20), ticks=20)
    assert reopt.started == 2  # the next re-optimisation still starts


async def test_a_fit_failing_after_tracking_ended_is_still_counted(caplog):
    counters: dict[str, int] = {}
    models = FakeModels(fail=True)
    reopt = Reoptimiser(10, "g", counters)
    reopt.maybe_start(FakeTracker(models, pushes_done=10), ticks=0)
    fit = reopt._fit
    reopt.close()
    models.release.set()
    await asyncio.wait({fit})
    await asyncio.sleep(0)  # done callbacks run on the next loop iteration
    assert reopt.failed == 1 and counters == {"reoptimise_failures": 1}
    assert "still running at the end of tracking failed" in caplog.text


def test_disabled_never_starts():
    reopt = Reoptimiser(0, "g")
    reopt.maybe_start(FakeTracker(FakeModels(), pushes_done=100), ticks=0)
    assert reopt._fit is None and reopt.started == 0
