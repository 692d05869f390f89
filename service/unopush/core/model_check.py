"""How far a model's Gamma and Gamma^-1 agree with each other. Pure, no I/O.

The MPC proposes every control with Gamma^-1 and judges it with Gamma. If Gamma predicts that
Gamma^-1's control for a wished motion goes somewhere else, the proposals are wrong before any
rollout is scored. A cylinder moves the way it is pushed, so ten random pushes map every direction
smoothly. A box moves along the normal of the face it is pushed on, whatever the push direction;
ten random pushes give each face one to three samples, and a motion between two faces has no push
that makes it. Measured on the study's models (N = 10): Gamma(Gamma^-1(g)) misses the wished
direction by a median 4-10 degrees on the cylinder X, 20-60 degrees on B, C and D learned on
themselves (docs/studies.md, "Settings #4 against #2").
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

# a wished direction missed by more than this counts as wrong: the push then goes to another side
WRONG_DIRECTION_DEG = 45.0


@dataclass(frozen=True)
class InverseConsistency:
    """Over ``directions`` wished motions of ``step_m`` (m) evenly round the object, no rotation: the
    median and largest angle (deg) between the wish and Gamma's prediction for Gamma^-1's control,
    and how many of them miss by more than ``WRONG_DIRECTION_DEG``."""

    directions: int
    step_m: float
    median_deg: float
    max_deg: float
    wrong: int

    def to_dict(self) -> dict:
        return asdict(self)


def inverse_consistency(models, step_m: float | None = None, directions: int = 16) -> InverseConsistency:
    """The agreement of ``models``' Gamma^-1 (``inverse``) and Gamma (``forward``), see the module doc.
    ``step_m`` defaults to the models' ``typical_step_m`` (the motion the MPC asks for per control)."""
    if directions < 1:
        raise ValueError(f"directions must be >= 1, got {directions}")
    step = float(step_m if step_m is not None else models.typical_step_m)
    angles = np.linspace(0.0, 2.0 * math.pi, directions, endpoint=False)
    wishes = np.stack([step * np.cos(angles), step * np.sin(angles), np.zeros(directions)], axis=1)
    predicted = np.asarray(models.forward(models.inverse(wishes)), dtype=float)
    miss = np.abs((np.arctan2(predicted[:, 1], predicted[:, 0]) - angles + math.pi) % (2.0 * math.pi) - math.pi)
    miss_deg = np.degrees(miss)
    return InverseConsistency(directions, step, float(np.median(miss_deg)), float(miss_deg.max()),
                              int((miss_deg > WRONG_DIRECTION_DEG).sum()))
