"""A run record's folder is always directly inside the runs folder, whatever the goal id says."""

from __future__ import annotations

import pytest
from unopush.errors import ProtocolError
from unopush.service.records import RunRecord, run_folder


@pytest.mark.parametrize("goal_id", ["..", ".", "", "a/..", "../runs2", "a/b", "/etc"])
def test_ids_that_leave_the_runs_folder_are_refused(tmp_path, goal_id):
    with pytest.raises(ProtocolError) as err:
        run_folder(tmp_path / "runs", goal_id)
    assert err.value.field == "goal_id"


def test_a_symlink_planted_in_the_runs_folder_is_refused(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "g1").symlink_to(tmp_path)
    with pytest.raises(ProtocolError):
        run_folder(runs, "g1")


def test_an_ordinary_id_names_its_folder_as_configured(tmp_path):
    assert run_folder(tmp_path / "runs", "g-1_a") == tmp_path / "runs" / "g-1_a"


def test_release_drops_what_the_record_collected(tmp_path):
    record = RunRecord("g1", tmp_path / "g1")
    record.log("/goal", {"goal_id": "g1"})
    record.actual_xy.append((0.0, 0.0))
    record.write({"status": "succeeded"})
    record.release()
    assert (record.messages, record.actual_xy, record.reference_xy) == ([], [], None)
    assert (tmp_path / "g1" / "result.json").exists()
