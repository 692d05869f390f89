"""The regression guard of the paper's studies: `unopush study settings --quick` (settings #1 and #2,
N = 10, object A, seed 0, true poses, lockstep) completes both runs within a documented bound.

Measured on main (docs/studies.md): #1 0.99 mm, #2 1.12 mm. Bound: both complete, each MAE at most
3 mm (a change that makes tracking on A worse by a factor of ~3 fails here)."""

from __future__ import annotations

import json
import subprocess

import pytest

from tests.support.processes import BIN

pytestmark = pytest.mark.integration

MAE_BOUND_MM = 3.0


@pytest.mark.timeout(1200)
def test_quick_settings_study_completes_within_the_bound(tmp_path):
    run = subprocess.run([str(BIN / "unopush"), "study", "settings", "--quick", "--out", str(tmp_path), "--json"],
                         capture_output=True, text=True, timeout=1100)
    assert run.returncode == 0, run.stderr[-2000:]
    out = json.loads(run.stdout.strip().splitlines()[-1])
    rows = out["rows"]
    assert sorted(r["setting"] for r in rows) == [1, 2], rows
    for row in rows:
        assert row["status"] == "succeeded" and row["mae_mm"] <= MAE_BOUND_MM, row
    assert all(line["runs"] == line["completed"] == 1 for line in out["table"]), out["table"]
    assert (tmp_path / "settings.md").exists() and (tmp_path / "settings.png").exists()
