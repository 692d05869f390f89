"""The batched hot paths equal the straightforward computations they replace.

* ``gp.predict_columns`` (all output columns in one matmul / exp / batched matmul, scales folded)
  == the per-column kernel computation == scikit-learn ``predict`` (atol 1e-9).
* ``SamplingPlanner.plan`` == ``tests.support.old_mpc.mpc_control`` (the single-function MPC it
  replaced, kept verbatim as the one oracle) bit for bit: every output and the random stream, for
  both rollout precisions, both model paths and the configuration switches, with one planner
  reused across calls, refits and model paths.
"""

from dataclasses import replace

import numpy as np
import pytest
from unopush.core.gp import PushModels, predict_columns
from unopush.core.mpc import MPCConfig
from unopush.core.planner import SamplingPlanner
from unopush.core.rollout_model import KernelRolloutModel, RolloutModel
from unopush.core.synthetic import analytic_push_dataset
from unopush.core.trajectories import circle

from tests.support import old_mpc


def oracle_config(**kw) -> MPCConfig:
    """An MPCConfig the old MPC can follow: it predates the horizon switch charge, so that one is off."""
    return MPCConfig(**{"switch_cost_horizon_m": 0.0, "forward_candidates": 0, **kw})


def make_dataset(n, seed):
    return analytic_push_dataset(n, np.random.default_rng(seed))


@pytest.fixture(scope="module")
def models():
    return PushModels().fit(make_dataset(30, 0), rng=np.random.default_rng(0))


def per_column_mean(bank, X):
    """The plain GP posterior mean, one column at a time."""
    out = np.empty((len(X), len(bank.amplitude)))
    for j in range(len(bank.amplitude)):
        a, b = X / bank.length_scales[j], bank.X / bank.length_scales[j]
        sq = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
        k = bank.amplitude[j] * np.exp(-0.5 * np.maximum(sq, 0.0))
        out[:, j] = k @ bank.alpha[j] * bank.y_std[j] + bank.y_mean[j]
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_batched_gp_equals_per_column_and_sklearn(seed):
    rng = np.random.default_rng(seed)
    m = PushModels().fit(make_dataset(int(rng.integers(5, 40)), seed), rng=rng)
    fwd, inv = m.sklearn_regressors()
    U = np.stack([rng.uniform(-4, 4, 40), rng.uniform(-0.3, 0.3, 40)], 1)
    G = m.forward(U) + rng.normal(0, 1e-3, (40, 3))
    for which, regs, X in (("forward", fwd, m.control_features(U)), ("inverse", inv, m.motion_features(G))):
        b = m.bank(which)
        sk = np.stack([r.predict(X) for r in regs], 1) * b.y_std + b.y_mean
        plain = per_column_mean(b, X)
        assert np.allclose(plain, sk, atol=1e-9, rtol=0)
        assert np.allclose(b.predict(X), plain, atol=1e-9, rtol=0)
        WT, w = b.kernel_arrays()
        Xa = np.vstack([X.T, X.T ** 2, np.ones(len(X))])
        assert np.allclose(predict_columns(WT, w, Xa)[:, 0].T, plain, atol=1e-9, rtol=0)
    # the public (n, .) API with folded feature / unit scales
    fb = m.bank("forward")
    scale = np.array([1e-3, 1e-3, np.pi / 180.0])
    assert np.allclose(m.forward(U), per_column_mean(fb, m.control_features(U)) * scale, atol=1e-12, rtol=0)
    Yi = per_column_mean(m.bank("inverse"), m.motion_features(G))
    Ui = m.inverse(G)
    assert np.allclose(Ui[:, 0], np.arctan2(Yi[:, 1], Yi[:, 0]), atol=1e-9)
    assert np.allclose(Ui[:, 1], np.clip(Yi[:, 2], -0.3, 0.3), atol=1e-9)


class GenericModel:
    """The models through the plain RolloutModel protocol only (no rollout_kernels)."""

    def __init__(self, m):
        self.m = m
        self.typical_step_m = m.typical_step_m

    def forward(self, U):
        return self.m.forward(U)

    def inverse(self, G):
        return self.m.inverse(G)


CONFIGS = [
    {},
    {"samples": 200},
    {"samples": 10, "horizon": 5},
    {"samples": 30, "angle_weight": 0.05, "later_perturb_scale": 1.0, "target_heading": True, "cost": "paper"},
    {"samples": 30, "include_greedy": False, "clamp_desired": False, "lookahead": 1, "later_perturb_scale": 0.5},
    {"samples": 20, "max_change": 0.0, "include_previous": False, "rollout_window": 3, "window": 5},
    {"samples": 25, "angle_weight": 0.05, "target_heading": True, "switch_cost_m": 0.0},
    {"samples": 1, "horizon": 3, "cost": "paper"},
    {"samples": 0},
    {"horizon": 0},
]
REF = circle(0.15, spacing=0.0024).points


def states(n: int):
    """Seeded (pose, progress index, u_prev) near the circle; one start near its end, u_prev None
    for every third."""
    for seed in range(n):
        r0 = np.random.default_rng(100 + seed)
        j = int(r0.integers(0, len(REF) - 1)) if seed else len(REF) - 3
        pose = np.array([*(REF[j, :2] + r0.normal(0, 0.003, 2)), r0.normal(0, 0.3)])
        u_prev = None if seed % 3 == 0 else np.array([r0.uniform(-3, 3), r0.uniform(-0.2, 0.2)])
        yield seed, pose, j, u_prev


def assert_identical(new, old):
    assert new.control.dtype == old.control.dtype and np.array_equal(new.control, old.control)
    assert new.cost == old.cost and new.target_index == old.target_index
    assert new.best_rollout.dtype == old.best_rollout.dtype and np.array_equal(new.best_rollout, old.best_rollout)
    assert new.costs.dtype == old.costs.dtype and np.array_equal(new.costs, old.costs)


def compare(planner, model, cfg, n_states: int = 6):
    """``planner.plan`` against the oracle on ``n_states`` states (same rng seeds; the streams must
    end in the same state)."""
    prepared = old_mpc.prepare_reference(REF)
    for seed, pose, j, u_prev in states(n_states):
        rng_old, rng_new = np.random.default_rng(seed), np.random.default_rng(seed)
        old = old_mpc.mpc_control(pose, REF, j, model, cfg, rng_old, prepared if seed % 2 else None, u_prev)
        new = planner.plan(pose, j, model, rng_new, u_prev)
        assert_identical(new, old)
        assert rng_new.bit_generator.state == rng_old.bit_generator.state


@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("kw", CONFIGS)
def test_planner_equals_oracle(models, kw, precision):
    cfg = oracle_config(**kw, kernel_precision=precision)
    planner = SamplingPlanner(REF, cfg)
    generic = GenericModel(models)
    assert isinstance(generic, RolloutModel) and not isinstance(generic, KernelRolloutModel)
    assert isinstance(models, KernelRolloutModel)
    compare(planner, models, cfg)
    compare(planner, generic, cfg)  # the same planner on the other model path
    compare(planner, models, cfg)  # and back: buffers reused


def test_planner_equals_oracle_across_refits(models):
    """A refit makes new kernels of another size (N grows): the planner rebinds its buffers."""
    m, cfg = models.copy(), oracle_config(samples=40)
    planner = SamplingPlanner(REF, cfg)
    ds = m.dataset.copy()
    for i in range(3):
        compare(planner, m, cfg, n_states=3)
        ds.add([0.3 + i, 0.05], [0.003, 0.001, 0.01])
        m.refit(ds)


def test_planner_equals_oracle_when_float32_falls_back(models):
    """Ill-conditioned models fail the float32 check: the float64 kernels run (another batch)."""
    m = models.copy()
    h = m.hyperparameters()
    for col in h["inverse"]:
        col["noise"], col["length_scales"] = 1e-6, [10.0, 10.0, 10.0]
    m._inv.set_hypers(h["inverse"])
    m.refit(m.dataset)
    assert m.rollout_kernels("float32").dtype == np.float64
    compare(SamplingPlanner(REF, oracle_config()), m, oracle_config())


def test_results_do_not_alias_the_reused_buffers(models):
    planner = SamplingPlanner(REF, oracle_config(samples=20))
    first = planner.plan(REF[0], 0, models, np.random.default_rng(0))
    kept = replace(first, control=first.control.copy(), best_rollout=first.best_rollout.copy(),
                   costs=first.costs.copy())
    planner.plan(REF[50] + 0.002, 50, models, np.random.default_rng(1), np.array([1.0, 0.1]))
    assert_identical(first, kept)


def test_later_perturb_scale_zero_draws_only_step_zero(models):
    """With ``later_perturb_scale == 0`` only step 0's perturbations are drawn: the first Q*3 normals of
    a full (L, Q, 3) draw, so the stream advances by exactly those."""
    cfg = oracle_config(samples=30)
    rng = np.random.default_rng(5)
    SamplingPlanner(REF, cfg).plan(REF[3], 3, models, rng)
    used = np.random.default_rng(5)
    used.standard_normal(size=(cfg.samples, 3))
    assert rng.bit_generator.state == used.bit_generator.state
