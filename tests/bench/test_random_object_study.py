"""A small seeded version of the random-object study (issue: precision must hold on objects nobody
tuned for): `unopush objects random --seed 7 --count 2` (a box and a cylinder), setting #2 (model
learned on X from 10 pushes, transferred, online update), true poses, lockstep, a 0.1 m circle.

Measured on main with the contact-hull executor (docs/algorithm.md, "Contact hull"): box 3.21 mm
(max 13.9, 2916 steps), cylinder 0.97 mm (max 3.5, 1316 steps). Bound: both complete, each MAE
at most 6 mm (about twice the box's)."""

from __future__ import annotations

import json
import subprocess

import pytest

from tests.support.processes import BIN

pytestmark = pytest.mark.integration

MAE_BOUND_MM = 6.0


@pytest.mark.timeout(1500)
def test_generated_objects_complete_within_the_bound(tmp_path):
    specs = tmp_path / "objects"
    made = subprocess.run([str(BIN / "unopush"), "objects", "random", "--seed", "7", "--count", "2",
                           "--out", str(specs)], capture_output=True, text=True, timeout=60)
    assert made.returncode == 0, made.stderr
    files = sorted(str(p) for p in specs.glob("*.json"))
    assert [f.rsplit("-", 1)[-1] for f in files] == ["box.json", "cylinder.json"]
    study = subprocess.run([str(BIN / "unopush"), "study", "sim", "--objects", *files, "--settings", "2",
                            "--seed", "0", "--radius-m", "0.1", "--store", str(tmp_path / "models"),
                            "--runs", str(tmp_path / "runs"), "--json"],
                           capture_output=True, text=True, timeout=1400)
    assert study.returncode == 0, study.stderr[-2000:]
    runs = json.loads(study.stdout.strip().splitlines()[-1])["runs"]
    assert len(runs) == 2
    for run in runs:
        assert run["status"] == "succeeded", run
        assert run["mae_mm"] <= MAE_BOUND_MM, run
