"""The naive baseline of Alg. 4 for ``unopush bench mpc``: loops over rollouts and steps and calls
scikit-learn ``predict`` once per output column per step per rollout (what the batched planner is
timed against; not used by the loop)."""

from __future__ import annotations

import numpy as np

from unopush.core.greedy import clamp_motions
from unopush.core.mpc import MPCConfig, MPCResult
from unopush.core.mpc_reference import arc_lengths
from unopush.core.se2 import compose_xyt, distance, nearest_waypoint, relative_xyt


def first_target(ref: np.ndarray, pose: np.ndarray, progress_index: int, cfg: MPCConfig) -> int:
    """Index of Y_{j*+1} for the current pose (for reporting)."""
    return nearest_waypoint(pose, ref, progress_index, cfg.window, cfg.angle_weight) + 1


def naive_mpc_control(pose_xyt, reference, progress_index: int, model, cfg: MPCConfig,
                      rng: np.random.Generator) -> MPCResult:
    """Alg. 4 one rollout and one step at a time; ``model`` must be a ``PushModels`` (it provides
    the equivalent scikit-learn regressors). ``reference`` (M, 3), ``pose_xyt`` (3,)."""
    ref = np.asarray(reference, dtype=float)
    pose = np.asarray(pose_xyt, dtype=float)
    fwd_regs, inv_regs = model.sklearn_regressors()
    fb, ib = model.bank("forward"), model.bank("inverse")

    def inv(g):
        x = model.motion_features(g[None])
        y = np.array([r.predict(x)[0] for r in inv_regs]) * ib.y_std + ib.y_mean
        lim = model.config.beta_limit_rad
        return np.array([np.arctan2(y[1], y[0]), np.clip(y[2], -lim, lim)])

    def fwd(u):
        x = model.control_features(u[None])
        y = np.array([r.predict(x)[0] for r in fwd_regs]) * fb.y_std + fb.y_mean
        return y * model._out_scale

    M = len(ref)
    s = arc_lengths(ref)
    best = (np.inf, None, None)
    for _q in range(max(cfg.samples, 1)):
        X, idx, cost, u0, traj = pose.copy(), progress_index, 0.0, None, [pose.copy()]
        for k in range(cfg.horizon):
            idx = nearest_waypoint(X, ref, idx, cfg.window, cfg.angle_weight)
            if k > 0:
                cost += float(distance(X, ref[idx], cfg.angle_weight))
            g = relative_xyt(X, ref[min(idx + 1, M - 1)])
            xi = rng.normal(size=3) * np.array([cfg.perturb_xy_m, cfg.perturb_xy_m, cfg.perturb_theta_rad])
            u = inv(clamp_motions(compose_xyt(g, xi)[None], model, cfg)[0])
            u0 = u if k == 0 else u0
            X = compose_xyt(X, fwd(u))
            traj.append(X)
        idx = nearest_waypoint(X, ref, idx, cfg.window, cfg.angle_weight)
        cost += float(distance(X, ref[idx], cfg.angle_weight))
        if cfg.cost == "progress":
            nominal = min(cfg.horizon * cfg.step_m, s[-1] - s[progress_index])
            cost += cfg.progress_weight * max(nominal - (s[idx] - s[progress_index]), 0.0)
        if cost < best[0]:
            best = (cost, u0, np.array(traj))
    return MPCResult(best[1], best[0], best[2], first_target(ref, pose, progress_index, cfg))
