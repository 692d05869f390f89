"""The greedy control of the paper (the MPC with Q = 0) and the desired-motion clamp it shares with
the sampling planner."""

from __future__ import annotations

import numpy as np

from unopush.core.mpc import MPCConfig
from unopush.core.rollout_model import RolloutModel
from unopush.core.se2 import nearest_waypoint, relative_xyt


def clamp_motions(G: np.ndarray, model, cfg: MPCConfig) -> np.ndarray:
    """Scale rows of ``G`` (n, 3) whose translation exceeds ``model.typical_step_m`` (in place;
    only with ``cfg.clamp_desired`` and a model offering that attribute). Returns ``G``."""
    step = getattr(model, "typical_step_m", None) if cfg.clamp_desired else None
    if step:
        n = np.hypot(G[:, 0], G[:, 1])
        f = np.minimum(1.0, step / np.maximum(n, 1e-12))
        G *= f[:, None]
    return G


def greedy_control(pose_xyt, reference, progress_index: int, model: RolloutModel, cfg: MPCConfig):
    """``Gamma^-1(X^-1 Y_{j*+1})`` (clamped, see ``clamp_motions``) with j* the nearest waypoint of
    ``reference`` (M, 3) in ``cfg.window`` waypoints from ``progress_index``, for the pose (3,).
    Returns (u (2,) rad, j*, j*+1 clipped to the last waypoint)."""
    ref = np.asarray(reference, dtype=float)
    j = nearest_waypoint(pose_xyt, ref, progress_index, cfg.window, cfg.angle_weight)
    target = min(j + 1, len(ref) - 1)
    g = relative_xyt(np.asarray(pose_xyt, dtype=float), ref[target])
    return model.inverse(clamp_motions(g[None], model, cfg))[0], j, target
