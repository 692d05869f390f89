"""PlanNote.to_json: rounded numbers, and null for a cost JSON cannot hold (infinite)."""

from __future__ import annotations

import json
import math

from unopush.core.plan_note import PlanNote


def test_an_infinite_cost_is_written_as_null_and_the_rest_rounded():
    note = PlanNote(control=(0.1234567891, -0.5), cost=1.0000004, greedy_cost=math.inf, keep_cost=None,
                    median_cost=math.inf, relaxed=True, progress_index=3, target_index=7,
                    predicted_end=(0.1, 0.2, 0.3))
    out = note.to_json()
    assert out["greedy_cost"] is None and out["median_cost"] is None and out["keep_cost"] is None
    assert out["control"] == [0.123457, -0.5] and out["cost"] == 1.0
    json.dumps(out, allow_nan=False)  # standard JSON: raises on inf / nan
