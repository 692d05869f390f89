"""float32 vs float64 rollouts on the same MPC decisions: the seeded states of docs/algorithm.md,
"Rollout precision" (``unopush bench precision`` reports them, tests/core/test_float32_rollouts.py
bounds them)."""

from __future__ import annotations

import numpy as np

from unopush.core.mpc import MPCConfig, MPCResult
from unopush.core.mpc_reference import PreparedReference
from unopush.core.planner import SamplingPlanner
from unopush.core.trajectories import circle

PRECISIONS = ("float64", "float32")


def precision_pairs(models, cost: str, states: int = 40) -> list[tuple[MPCResult, MPCResult]]:
    """(float64, float32) MPC results on ``states`` seeded states near a 0.15 m circle, Q = 200."""
    ref = circle(0.15, spacing=0.0024).points
    prepared = PreparedReference(ref)
    planners = [SamplingPlanner(prepared, MPCConfig(samples=200, cost=cost, kernel_precision=p)) for p in PRECISIONS]
    out = []
    for seed in range(states):
        r0 = np.random.default_rng(1000 + seed)
        j = int(r0.integers(0, len(ref) - 1))
        pose = np.array([*(ref[j, :2] + r0.normal(0, 0.003, 2)), r0.normal(0, 0.3)])
        u_prev = np.array([r0.uniform(-3, 3), r0.uniform(-0.2, 0.2)])
        out.append(tuple(p.plan(pose, j, models, np.random.default_rng(seed), u_prev) for p in planners))
    return out


def regret_and_deviation(pairs) -> tuple[list[float], list[float]]:
    """Per pair: float64's cost of float32's choice minus float64's best (m); median |cost difference| (m)."""
    regrets = [float(a.costs[int(np.argmin(b.costs))] - a.costs.min()) for a, b in pairs]
    deviations = [float(np.median(np.abs(a.costs - b.costs))) for a, b in pairs]
    return regrets, deviations
