"""The benchmark's naive baseline (one rollout, one step, one scikit-learn ``predict`` at a time)
runs and returns a control, its predicted rollout and the first target."""

import numpy as np
from unopush.bench.naive_mpc import naive_mpc_control
from unopush.core.mpc import MPCConfig
from unopush.core.synthetic_runs import synthetic_models
from unopush.core.trajectories import circle


def test_naive_mpc_runs():
    models = synthetic_models(10)
    ref = circle(0.15).points
    r = naive_mpc_control([0, 0, 0], ref, 0, models, MPCConfig(samples=2, horizon=3), np.random.default_rng(0))
    assert r.control.shape == (2,) and r.best_rollout.shape == (4, 3) and np.isfinite(r.cost)
    assert r.target_index == 1
