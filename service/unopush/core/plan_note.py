"""What the run record keeps of one MPC choice (pure data, no I/O)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class PlanNote:
    """One MPC choice as the run record keeps it (m, rad): the chosen control and its rollout's cost,
    the costs of the greedy rollout (0) and of the one keeping u_prev (1, None without u_prev), the
    median rollout cost, whether the smoothness constraints were relaxed (recovery or no u_prev), the
    progress and target waypoints, and the pose the best rollout predicts at the horizon's end."""

    control: tuple[float, float]
    cost: float
    greedy_cost: float | None
    keep_cost: float | None
    median_cost: float | None
    relaxed: bool
    progress_index: int
    target_index: int
    predicted_end: tuple[float, float, float]

    def to_json(self) -> dict:
        def r(v):  # an infinite cost (a rollout the constraints rule out) is null: JSON has no Infinity
            return None if v is None or not math.isfinite(v) else round(float(v), 6)
        return {"control": [r(v) for v in self.control], "cost": r(self.cost), "greedy_cost": r(self.greedy_cost),
                "keep_cost": r(self.keep_cost), "median_cost": r(self.median_cost), "relaxed": self.relaxed,
                "progress_index": self.progress_index, "target_index": self.target_index,
                "predicted_end": [r(v) for v in self.predicted_end]}
