"""The paper's setting #2 vs #1 in miniature: a model learned on cylinder X and transferred to a
different synthetic object (a larger disc, A) tracks the circle better with online update than
without. Means over seeds with a margin measured by `unopush study synthetic --objects A
--settings 1,2` (3 seeds: #1 2.03 mm, #2 1.04 mm)."""

from __future__ import annotations

import numpy as np
from unopush.core.synthetic_runs import run_study

SEEDS = [0, 1]
MARGIN_MM = 0.3       # #2 must beat #1 by at least this much (mean MAE)
COMPLETE_MAE_MM = 4.0  # and both must complete below this


def test_online_update_beats_no_update_after_transfer():
    res = run_study(["A"], [1, 2], [50], [20], SEEDS)
    by_setting = {s: [r for r in res["runs"] if r["setting"] == s] for s in (1, 2)}
    for runs in by_setting.values():
        assert all(r["completed"] for r in runs), runs
        assert all(r["mae_mm"] < COMPLETE_MAE_MM for r in runs), runs
    no_update = np.mean([r["mae_mm"] for r in by_setting[1]])
    update = np.mean([r["mae_mm"] for r in by_setting[2]])
    assert update + MARGIN_MM < no_update, (update, no_update)
