"""The model phase of a goal: load a stored model (transfer), learn one by exploring and save it, or
build the analytic model of the goal's object spec (the comparison controller).

Everything heavy runs in worker threads: reading the store, rebuilding a stored model (its
``from_dict`` refits every GP), the hyper-parameter optimisation, the save and the analytic model's
grid.
"""

from __future__ import annotations

import asyncio
import logging
import time

import numpy as np

from unopush.core.analytic_model import AnalyticPushModel
from unopush.core.gp import PushModels
from unopush.core.model_check import WRONG_DIRECTION_DEG, inverse_consistency
from unopush.errors import ModelError, SpecError
from unopush.protocol import AnalyticModelSource, Goal, ModelSummary
from unopush.service.context import GoalContext
from unopush.service.goal_config import GoalController
from unopush.service.model_store import ModelStore
from unopush.service.tick_loop import TickLoop
from unopush.service.ticker import Ticker

log = logging.getLogger("unopush.service.models")


async def load_models(store: ModelStore, name: str) -> tuple[PushModels, str]:
    """A stored model and its name (``ModelError`` if it is missing or damaged)."""
    summary, data = await asyncio.to_thread(store.load, name)
    models = await asyncio.to_thread(PushModels.from_dict, data)
    return models, summary.name


async def learn_models(goal: Goal, ctx: GoalContext, controller: GoalController, loop: TickLoop, ticker: Ticker,
                       rng: np.random.Generator) -> tuple[PushModels, str | None]:
    """Explore ``goal.models.pushes`` random pushes, fit the models with hyper-parameter optimisation
    and save them under ``goal.models.save_as`` if given; the models and their stored name (or None)."""
    src = goal.models
    explorer = controller.explorer(src.pushes, rng)
    await loop.drive(explorer, ticker, phase="exploring")
    dataset = explorer.dataset
    models = await asyncio.to_thread(lambda: PushModels().fit(dataset, optimise=True, rng=rng))
    check = await asyncio.to_thread(inverse_consistency, models)
    # a box learned from a few random pushes maps many wished directions to pushes that go elsewhere
    # (core/model_check.py): say so where the user sees it, the goal goes on
    log.log(logging.WARNING if check.wrong > check.directions // 4 else logging.INFO,
            "learned from %d pushes: Gamma(Gamma^-1(g)) misses the wish by %.0f deg (median), %d/%d directions "
            "beyond %.0f deg", len(dataset), check.median_deg, check.wrong, check.directions, WRONG_DIRECTION_DEG)
    if not src.save_as:
        return models, None
    pose = ctx.poses.value
    summary = ModelSummary(name=src.save_as, object=pose.object if pose else "",
                           created=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                           pushes=len(dataset), source_goal=goal.goal_id)
    meta = {"object": summary.object, "created": summary.created, "pushes": len(dataset),
            "source_goal": goal.goal_id}
    await asyncio.to_thread(ctx.store.save, src.save_as, models.to_dict(metadata=meta), summary)
    return models, src.save_as


async def analytic_models(src: AnalyticModelSource, ctx: GoalContext,
                          controller: GoalController) -> tuple[AnalyticPushModel, str]:
    """The analytic model of ``src.spec`` for this goal's execution (push distance, virtual radius,
    approach limit) and the endpoint's pusher (radius and height, the simulator's while the endpoint
    has not described itself), and its name ``analytic:<object>``; ``ModelError`` for a bad spec."""
    from unopush_sim.analytic import analytic_model_from_data  # spec parsing and the outline: no PyBullet

    ex = controller.config.execution
    options = {"push_distance_m": ex.push_distance_m, "virtual_radius_m": ex.virtual_radius_m,
               "max_approach_m": ex.max_approach_m}
    info = ctx.endpoint.info
    if info is not None:
        options.update(pusher_radius_m=info.pusher_radius_m, push_height_m=info.push_height_m)
    try:
        model = await asyncio.to_thread(analytic_model_from_data, dict(src.spec), **options)
    except SpecError as exc:
        raise ModelError(f"analytic model: models.spec.{exc}") from exc
    except ValueError as exc:  # an outline or pressure the model cannot use
        raise ModelError(f"analytic model: {exc}") from exc
    return model, f"analytic:{model.metadata['object']}"
