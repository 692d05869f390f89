"""float32 rollout kernels: chosen only when a per-fit check against float64 passes, and then the
MPC's costs and choices stay within the float32 error of the float64 ones."""

import numpy as np
import pytest
from unopush.core.gp import FLOAT32_TOLERANCE, predict_columns
from unopush.core.rollout_precision import precision_pairs, regret_and_deviation
from unopush.core.synthetic_runs import synthetic_models
from unopush.errors import ModelError


@pytest.fixture(scope="module")
def models():
    return synthetic_models(50, 0)


def test_float32_kernels_pass_the_check_and_predict_within_tolerance(models):
    k64, k32 = models.rollout_kernels("float64"), models.rollout_kernels("float32")
    assert k64.dtype == np.float64 and k32.dtype == np.float32
    assert 0.0 < k32.error_ratio <= 1.0
    assert models.rollout_kernels("float32") is k32  # built once per fit
    rng = np.random.default_rng(7)  # points the check did not see
    U = np.stack([rng.uniform(-np.pi, np.pi, 300), rng.uniform(-0.3, 0.3, 300)], 1)
    XaT = models._control_rows(U)
    err = np.abs(predict_columns(*k32.forward, XaT.astype(np.float32))[:, 0] - predict_columns(*k64.forward, XaT)[:, 0])
    assert (err.max(axis=1) <= 2 * FLOAT32_TOLERANCE["forward"]).all()
    models.refit(models.dataset)
    assert models.rollout_kernels("float32") is not k32  # a refit re-checks


def test_ill_conditioned_models_fall_back_to_float64(models):
    m = models.copy()
    h = m.hyperparameters()
    for col in h["inverse"]:  # smooth and near-noiseless: K ill-conditioned, huge alternating weights
        col["noise"], col["length_scales"] = 1e-6, [10.0, 10.0, 10.0]
    m._inv.set_hypers(h["inverse"])
    m.refit(m.dataset)
    k = m.rollout_kernels("float32")
    assert k.dtype == np.float64 and k is m.rollout_kernels("float64")
    with pytest.raises(ModelError):
        m.rollout_kernels("float16")


@pytest.mark.parametrize("cost", ["paper", "progress"])
def test_float32_mpc_stays_close_to_float64(models, cost):
    pairs = precision_pairs(models, cost, states=40)
    assert all(b.control.dtype == np.float64 and b.best_rollout.dtype == np.float64 for _, b in pairs)
    regrets, deviations = regret_and_deviation(pairs)  # float32's choice under float64's costs
    # costs are sums of 20 distances (m); float32 rollouts drift by micrometres
    assert np.median(deviations) < 2e-5
    # "paper" is continuous in the poses; "progress" jumps by a waypoint's progress (1.2 mm) when a
    # nearest waypoint flips, so a near-tie may flip too
    assert max(regrets) < (1e-4 if cost == "paper" else 2e-3)
    assert np.median(regrets) == 0.0
