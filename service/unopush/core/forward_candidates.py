"""First controls chosen by Gamma itself: the grid controls whose predicted motion is nearest a wish.

The MPC proposes with Gamma^-1 and judges with Gamma. Where the two disagree (few pushes, or a box
whose pushes all move it along a face normal: ``core.model_check``) Gamma^-1 answers a wished motion
with a control that Gamma predicts to go elsewhere, sometimes the opposite way, and every rollout
then starts alike. Inverting Gamma by search gives candidates that agree with the judge by
construction: Gamma is evaluated on a fixed grid of controls (alpha all round, a few betas) and the
controls whose prediction lies nearest the desired first motion join the rollouts
(``MPCConfig.forward_candidates``).
"""

from __future__ import annotations

import numpy as np

from unopush.core.se2 import wrap_angle

ALPHA_STEPS = 72                 # 5 degrees apart
BETAS_RAD = (-0.2, 0.0, 0.2)     # inside the models' beta limit (0.3 rad)


def control_grid(alpha_steps: int = ALPHA_STEPS, betas=BETAS_RAD) -> np.ndarray:
    """``(alpha_steps * len(betas), 2)`` controls (rad): every alpha step with every beta."""
    alpha = wrap_angle(2.0 * np.pi * np.arange(alpha_steps) / alpha_steps)
    a, b = np.meshgrid(alpha, np.asarray(betas, dtype=float), indexing="ij")
    return np.stack([a.ravel(), b.ravel()], 1)


def motion_distance(G: np.ndarray, wish: np.ndarray) -> np.ndarray:
    """``(n,)`` distances of body-frame motions ``G (n, 3)`` from ``wish (3,)`` (m, m, rad), in the
    units the models are fitted in (mm, mm, deg: a degree of turn counts as a millimetre)."""
    d = np.asarray(G, dtype=float) - np.asarray(wish, dtype=float)
    return np.sqrt((1e3 * d[:, 0]) ** 2 + (1e3 * d[:, 1]) ** 2 + np.degrees(wrap_angle(d[:, 2])) ** 2)


def nearest_forward_controls(model, wish, n: int, grid: np.ndarray) -> np.ndarray:
    """``(min(n, len(grid)), 2)`` controls of ``grid`` whose ``model.forward`` prediction is nearest
    ``wish`` (3,), nearest first (ties by grid order)."""
    n = max(min(int(n), len(grid)), 0)
    if n == 0:
        return np.zeros((0, 2))
    d = motion_distance(model.forward(grid), wish)
    return grid[np.argsort(d, kind="stable")[:n]].copy()
