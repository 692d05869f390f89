"""The batched hot paths equal the straightforward computations they replaced.

* ``gp.predict_columns`` (all output columns in one matmul / exp / batched matmul, scales folded)
  == the per-column kernel computation == scikit-learn ``predict`` (atol 1e-9).
* ``mpc_control`` (float64 kernels) == ``reference_mpc_control`` below (the previous implementation, kept verbatim:
  per-step (Q, 3) arrays, clipped windows, hypot distances) on seeded inputs and several configs;
  with ``later_perturb_scale == 0`` ``mpc_control`` draws only the step-0 perturbations it uses.
"""

import numpy as np
import pytest
from unopush.core.controls import control_distance
from unopush.core.gp import PushModels, predict_columns
from unopush.core.mpc import (
    MPCConfig,
    MPCResult,
    RolloutModel,
    _limit_change,
    clamp_motions,
    greedy_control,
    mpc_control,
    prepare_reference,
)
from unopush.core.se2 import nearest_waypoint, wrap_angle
from unopush.core.synthetic import analytic_push_dataset
from unopush.core.trajectories import circle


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
]


@pytest.mark.parametrize("kw", CONFIGS)
def test_mpc_equals_reference(models, kw):
    ref = circle(0.15, spacing=0.0024).points
    prepared = prepare_reference(ref)
    cfg = MPCConfig(**kw, kernel_precision="float64")  # the float32 path: test_float32_rollouts.py
    generic = GenericModel(models)
    assert isinstance(generic, RolloutModel)
    for seed in range(6):
        r0 = np.random.default_rng(100 + seed)
        j = int(r0.integers(0, len(ref) - 1)) if seed else len(ref) - 3  # one start near the end
        pose = np.array([*(ref[j, :2] + r0.normal(0, 0.003, 2)), r0.normal(0, 0.3)])
        u_prev = None if seed % 3 == 0 else np.array([r0.uniform(-3, 3), r0.uniform(-0.2, 0.2)])
        rng_a, rng_b = np.random.default_rng(seed), np.random.default_rng(seed)
        a = reference_mpc_control(pose, ref, j, models, cfg, rng_a, prepared, u_prev)
        b = mpc_control(pose, ref, j, models, cfg, rng_b, prepared if seed % 2 else None, u_prev)
        assert np.allclose(b.control, a.control, atol=1e-12, rtol=0), (seed, a.control, b.control)
        assert b.target_index == a.target_index
        assert np.allclose(b.costs, a.costs, atol=1e-10, rtol=0)
        assert np.allclose(b.best_rollout, a.best_rollout, atol=1e-10, rtol=0)
        if cfg.later_perturb_scale == 0.0:
            # only step 0's perturbations are drawn: the first Q*3 normals of the reference's
            # (L, Q, 3) draw (so the results above match); the stream advances by exactly those
            used = np.random.default_rng(seed)
            used.standard_normal(size=(cfg.samples, 3))
            assert rng_b.bit_generator.state == used.bit_generator.state
        else:
            assert rng_a.bit_generator.state == rng_b.bit_generator.state  # same random stream
        c = mpc_control(pose, ref, j, generic, cfg, np.random.default_rng(seed), prepared, u_prev)
        assert np.allclose(c.control, a.control, atol=1e-12, rtol=0)
        assert np.allclose(c.costs, a.costs, atol=1e-10, rtol=0)


# --- the previous implementation, verbatim (reference for the test above) -----------------------
def reference_mpc_control(pose_xyt, reference, progress_index: int, model: RolloutModel, cfg: MPCConfig,
                rng: np.random.Generator, prepared=None, u_prev=None) -> MPCResult:
    """Alg. 4: choose the first control of the best of Q sampled rollouts of length L.

    ``reference`` is ``(M, 3)`` waypoints (m, m, rad); ``progress_index`` the monotonic index of
    the object's progress; ``prepared`` optional ``prepare_reference(reference)`` to skip that work;
    ``u_prev`` the previously executed control (for ``switch_cost_m``), None if there is none.
    """
    ref = np.asarray(reference, dtype=float)
    pose = np.asarray(pose_xyt, dtype=float)
    M, Q, L = len(ref), int(cfg.samples), int(cfg.horizon)
    if Q <= 0 or L <= 0:
        u, j, target = greedy_control(pose, ref, progress_index, model, cfg)
        return MPCResult(u, 0.0, pose[None].copy(), target)
    rx, ry, rt, s = prepare_reference(ref) if prepared is None else prepared
    start = int(min(max(progress_index, 0), M - 1))
    j0 = nearest_waypoint(pose, ref, start, cfg.window, cfg.angle_weight)
    aw = cfg.angle_weight
    offs = np.arange(int(cfg.rollout_window))
    # all perturbations at once: (L, Q, 3); rollout 0 unperturbed if include_greedy
    xi = rng.normal(size=(L, Q, 3)) * np.array([cfg.perturb_xy_m, cfg.perturb_xy_m, cfg.perturb_theta_rad])
    if cfg.include_greedy:
        xi[:, 0] = 0.0
    if cfg.later_perturb_scale != 1.0:
        xi[1:] *= cfg.later_perturb_scale
    cxi, sxi = np.cos(xi[..., 2]), np.sin(xi[..., 2])
    theta0 = rt[j0] + float(wrap_angle(pose[2] - rt[j0]))  # heading on the reference's branch
    x = np.full(Q, pose[0])
    y = np.full(Q, pose[1])
    t = np.full(Q, theta0)
    idx = np.full(Q, j0)
    traj = np.empty((L + 1, 3, Q))
    traj[0] = (x, y, t)
    cost = np.zeros(Q)
    rows = np.arange(Q)
    last = M - 1
    G = np.empty((Q, 3))
    u0 = None
    keep_prev = bool(cfg.include_previous and u_prev is not None and Q > 1)
    clip = bool(u_prev is not None and cfg.max_change > 0)
    up = None if u_prev is None else np.asarray(u_prev, dtype=float)
    for k in range(L + 1):
        if k > 0:
            # nearest waypoint in a short window ahead of each rollout's own index (monotonic)
            cand = idx[:, None] + offs
            np.minimum(cand, last, out=cand)
            d = np.hypot(rx[cand] - x[:, None], ry[cand] - y[:, None])
            if aw:
                d += aw * np.abs(rt[cand] - t[:, None])
            jj = d.argmin(axis=1)
            idx = cand[rows, jj]
            cost += d[rows, jj]  # min_j Delta(Y_j, X_k), k = 1..L
            if k == L:
                break
        tg = np.minimum(idx + cfg.lookahead, last)
        # desired body-frame motion g = X^-1 Y_{j*+1}, then g . g_xi
        c, sn = np.cos(t), np.sin(t)
        dx, dy = rx[tg] - x, ry[tg] - y
        gx, gy, gt = c * dx + sn * dy, c * dy - sn * dx, rt[tg] - t
        cg, sg = np.cos(gt), np.sin(gt)
        xk, yk = xi[k, :, 0], xi[k, :, 1]
        G[:, 0] = gx + cg * xk - sg * yk
        G[:, 1] = gy + sg * xk + cg * yk
        G[:, 2] = (gt if cfg.target_heading else 0.0) + xi[k, :, 2]
        U = model.inverse(clamp_motions(G, model, cfg))
        if k == 0:
            if clip:
                _limit_change(U[1:] if cfg.include_greedy else U, up, cfg.max_change)
            if keep_prev:
                U[1] = up
            u0 = U
        g = model.forward(U)
        # X_{k+1} = X_k . Gamma(u)
        x = x + c * g[:, 0] - sn * g[:, 1]
        y = y + sn * g[:, 0] + c * g[:, 1]
        t = t + g[:, 2]
        traj[k + 1] = (x, y, t)
    del cxi, sxi
    if cfg.cost == "progress":
        nominal = min(L * cfg.step_m, s[-1] - s[j0])
        shortfall = np.maximum(nominal - (s[idx] - s[j0]), 0.0)
        cost += cfg.progress_weight * shortfall
    elif cfg.cost != "paper":
        raise ValueError(f"unknown MPC cost {cfg.cost!r}")
    if u_prev is not None and cfg.switch_cost_m:
        cost += cfg.switch_cost_m * (control_distance(u0, np.asarray(u_prev, dtype=float)) >= cfg.sigma)
    q = int(np.argmin(cost))
    best = traj[:, :, q].copy()
    best[:, 2] = wrap_angle(best[:, 2])
    return MPCResult(u0[q].copy(), float(cost[q]), best, min(j0 + 1, last), cost)


