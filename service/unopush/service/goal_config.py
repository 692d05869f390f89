"""Goal + service config → what the goal's controller runs with.

The service's ``controller`` section (``ServiceConfig.controller``) gives every MPC, execution and
tracker option; a goal then sets its own:

* ``goal.mpc.horizon`` → ``mpc.horizon``, ``goal.mpc.samples`` → ``mpc.samples``;
* ``loop.rollout_precision`` → ``mpc.kernel_precision`` (the one switch of the rollout arithmetic:
  ``controller.mpc.kernel_precision`` is refused by ``load_config``);
* ``goal.speed_mps`` → ``execution.speed_mps``, ``loop.tick_s`` (1 / ``loop.rate_hz``) →
  ``execution.tick_s``, the endpoint's workspace → ``execution.workspace``;
* the endpoint's ``speed_limit_mps`` caps ``execution.travel_speed_mps`` (an endpoint with a lower
  limit, e.g. the Franka bridge's 0.1 m/s default, gets travel at its limit, not refused paths);
* ``goal.mpc.seed`` seeds the goal's one generator (exploration, MPC samples, GP optimiser).

With the default config this gives exactly the configs the service always used.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from unopush.core.controller_config import ControllerConfig
from unopush.core.session import Explorer, Tracker
from unopush.core.trajectories import Reference
from unopush.core.workspace import Workspace
from unopush.protocol import Goal
from unopush.service.config import ServiceConfig


@dataclass(frozen=True)
class GoalController:
    config: ControllerConfig    # the service's controller section with the goal's overrides applied
    seed: int                   # of the goal's generator

    def rng(self) -> np.random.Generator:
        return np.random.default_rng(self.seed)

    def explorer(self, n_pushes: int, rng: np.random.Generator) -> Explorer:
        return Explorer(n_pushes=n_pushes, exec_cfg=self.config.execution, rng=rng)

    def tracker(self, models, reference: Reference, online_update: bool, rng: np.random.Generator) -> Tracker:
        c = self.config
        return Tracker(models=models, reference=reference, mpc_cfg=c.mpc, exec_cfg=c.execution,
                       online_update=online_update, rng=rng, cfg=c.tracker)


def goal_controller(goal: Goal, config: ServiceConfig, workspace: Workspace | None,
                    speed_limit_mps: float | None = None) -> GoalController:
    """The controller settings of ``goal`` (see the module doc for what overrides what);
    ``speed_limit_mps`` is the endpoint's (None: unknown, no cap)."""
    base, loop = config.controller, config.loop
    travel = base.execution.travel_speed_mps
    if speed_limit_mps is not None:
        travel = min(travel, speed_limit_mps)
    execution = replace(base.execution, speed_mps=goal.speed_mps, tick_s=loop.tick_s, workspace=workspace,
                        travel_speed_mps=travel)
    mpc = replace(base.mpc, horizon=goal.mpc.horizon, samples=goal.mpc.samples,
                  kernel_precision=loop.rollout_precision)
    return GoalController(ControllerConfig(mpc=mpc, execution=execution, tracker=base.tracker), goal.mpc.seed)
