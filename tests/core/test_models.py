"""GP models: save/load identity, NumPy hot path == scikit-learn, Q = 0 == greedy."""

import json

import numpy as np
import pytest
from unopush.core.gp import PushModels
from unopush.core.greedy import clamp_motions
from unopush.core.mpc import MPCConfig
from unopush.core.planner import SamplingPlanner
from unopush.core.se2 import relative_xyt
from unopush.core.synthetic import analytic_push_dataset
from unopush.core.trajectories import circle
from unopush.errors import ModelError


def make_dataset(n=20, seed=0):
    return analytic_push_dataset(n, np.random.default_rng(seed), push_m=0.003, turn_per_beta=0.02)


@pytest.fixture(scope="module")
def models():
    return PushModels(metadata={"object": "test"}).fit(make_dataset(), rng=np.random.default_rng(1))


def test_save_load_identical(models):
    d = json.loads(json.dumps(models.to_dict(metadata={"source": "unit"})))
    assert d["format"] == "unopush.models/1" and d["metadata"]["N"] == 20
    loaded = PushModels.from_dict(d)
    U = np.random.default_rng(2).uniform(-3, 3, (30, 2))
    assert np.array_equal(loaded.forward(U), models.forward(U))
    G = models.forward(U)
    assert np.array_equal(loaded.inverse(G), models.inverse(G))
    with pytest.raises(ModelError):
        PushModels.from_dict({"format": "other"})


def test_hot_path_equals_sklearn(models):
    U = np.random.default_rng(3).uniform(-3, 3, (25, 2))
    fwd, inv = models.sklearn_regressors()
    b = models.bank("forward")
    sk = np.stack([r.predict(models.control_features(U)) for r in fwd], 1) * b.y_std + b.y_mean
    assert np.allclose(models.bank("forward").predict(models.control_features(U)), sk, atol=1e-9)
    std = np.stack([r.predict(models.control_features(U), return_std=True)[1] for r in fwd], 1) * b.y_std
    assert np.allclose(b.predict_std(models.control_features(U)), std, atol=1e-7)


def test_forward_learns_and_inverse_roundtrip(models):
    u = np.array([[np.pi, 0.0]])  # push from -x towards +x
    g = models.forward(u)[0]
    assert g[0] > 0.002 and abs(g[1]) < 0.001
    assert abs(models.inverse(g[None])[0, 0] - np.pi) % (2 * np.pi) < 0.3


def test_q0_equals_greedy(models):
    ref = circle(0.15).points
    pose = np.array([0.001, -0.001, 0.02])
    res = SamplingPlanner(ref, MPCConfig(samples=0)).plan(pose, 0, models, np.random.default_rng(0))
    g = relative_xyt(pose, ref[1])
    expected = models.inverse(clamp_motions(g[None], models, MPCConfig()))[0]
    assert np.array_equal(res.control, expected)


def test_mpc_runs(models):
    ref = circle(0.15).points
    r = SamplingPlanner(ref, MPCConfig(samples=10, horizon=5)).plan([0, 0, 0], 0, models, np.random.default_rng(0))
    assert r.control.shape == (2,) and r.best_rollout.shape == (6, 3) and np.isfinite(r.cost)
    assert r.costs.shape == (10,) and r.cost == r.costs.min()


def test_refit_and_copy(models):
    m = models.copy()
    ds = m.dataset.copy()
    ds.add([0.5, 0.0], [0.001, 0.001, 0.0])
    m.refit(ds)
    assert len(m.dataset) == len(ds) and len(models.dataset) == 20
