"""Fixtures of the bench tests."""

import pytest


@pytest.fixture
def recorded_study_runs(monkeypatch):
    """``study_named.run_study`` replaced by a recorder: each call appends ``(cells, opts, jobs)`` to
    the returned list and answers every cell with a succeeded row of MAE 1.0 mm (no stack starts)."""
    from unopush.bench import study_named
    from unopush.bench.study_cells import cell_row

    calls = []

    def fake_run(cells, opts, jobs):
        calls.append((cells, opts, jobs))
        return [cell_row(c, c.object) | {"status": "succeeded", "mae_mm": 1.0} for c in cells]

    monkeypatch.setattr(study_named, "run_study", fake_run)
    return calls
