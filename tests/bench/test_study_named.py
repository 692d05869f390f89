"""`unopush study NAME`: the dispatcher, and one cheap end-to-end run of a tiny cell list (integration)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from unopush.bench import study
from unopush.bench.study_cells import Cell, StackOptions
from unopush.bench.study_defs import STUDIES
from unopush.service.record_reader import read_record


def test_usage_lists_every_study_and_the_ones_not_built(capsys):
    assert study.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in ["sim", "synthetic", *STUDIES, "clutter", "tool"])


def test_an_unknown_study_exits_2():
    proc = subprocess.run([sys.executable, "-m", "unopush.cli", "study", "nonesuch"], capture_output=True, text=True)
    assert proc.returncode == 2 and "usage: unopush study" in proc.stderr


def test_a_named_studys_help_states_its_quick_cells(capsys):
    with pytest.raises(SystemExit) as stop:
        study.main(["mpc", "--help"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    assert "(Q, L) = (0, 20), (50, 5), (50, 20)" in out and "--jobs" in out


def test_generalise_without_objects_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as stop:
        study.main(["generalise", "--quick"])
    assert stop.value.code == 2


def test_main_runs_the_quick_cells_of_one_seed_and_prints_the_json_last(recorded_study_runs, tmp_path, capsys):
    seen = recorded_study_runs
    config = tmp_path / "service.json"
    assert study.main(["mpc", "--quick", "--seeds", "3,4", "--objects", "B,C", "--out", str(tmp_path), "--json",
                       "--jobs", "2", "--service-config", str(config)]) == 0
    cells, opts, jobs = seen[0]
    assert [(c.object, c.Q, c.L, c.seed) for c in cells] == [("B", 0, 20, 3), ("B", 50, 5, 3), ("B", 50, 20, 3)]
    assert jobs == 2 and opts.runs == tmp_path / "runs" and opts.service_config == config
    result = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert result["seeds"] == [3] and [g["completed"] for g in result["table"]] == [1, 1, 1]
    assert result["service_config"] == str(config)
    assert (tmp_path / "mpc.md").is_file()


def test_only_keeps_the_cells_whose_columns_take_the_given_values(recorded_study_runs, tmp_path, capsys):
    assert study.main(["settings", "--seeds", "0,1", "--objects", "A,B", "--only", "setting=1,2", "N=5,50",
                       "--out", str(tmp_path), "--json"]) == 0
    cells = recorded_study_runs[0][0]
    assert len(cells) == 2 * 2 * 2 * 2  # seeds x N x objects x settings
    assert {c.setting for c in cells} == {1, 2} and {c.N for c in cells} == {5, 50}
    result = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert {(g["setting"], g["N"]) for g in result["table"]} == {(1, 5), (2, 5), (1, 50), (2, 50)}
    assert "--only setting=1,2 N=5,50" in result["command"]


@pytest.mark.parametrize("only, message", [
    (["shape=1"], "KEY one of setting, N, Q, L"),
    (["setting"], "KEY one of setting, N, Q, L"),
    (["N=ten"], "values are integers"),
    (["N="], "names no value"),
    (["setting=7"], "leaves no cell"),
])
def test_a_bad_only_is_a_usage_error_that_runs_nothing(monkeypatch, tmp_path, capsys, only, message):
    from unopush.bench import study_named

    monkeypatch.setattr(study_named, "run_study", lambda *a: pytest.fail("ran a study"))
    with pytest.raises(SystemExit) as stop:
        study.main(["settings", "--out", str(tmp_path), "--only", *only])
    assert stop.value.code == 2 and message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


@pytest.mark.integration
def test_a_tiny_study_runs_through_the_stack_and_writes_its_files(tmp_path):
    from unopush.bench.study_named import run_study, write_outputs

    # N = 10 (the paper's): with N = 3, and since the horizon switch charge with N = 5, A leaves the table
    cell = Cell("A", 2, 10, 10, 5, {"kind": "circle", "radius_m": 0.05})
    config = tmp_path / "service.json"  # an option's value reaches every run's controller
    config.write_text(json.dumps({"controller": {"execution": {"max_reposition_ticks": 201}}}))
    opts = StackOptions(store=tmp_path / "models", runs=tmp_path / "runs", timeout_s=120.0, service_config=config)
    rows = run_study([cell], opts)
    result = write_outputs(STUDIES["mpc"], rows, {"command": "test", "seeds": [0], "objects": ["A"]}, tmp_path)
    assert rows[0]["status"] == "succeeded" and rows[0]["mae_mm"] is not None, rows[0].get("reason")
    assert [(r["Q"], r["L"], r["runs"], r["completed"]) for r in result["table"]] == [(10, 5, 1, 1)]
    for name in ("mpc.json", "mpc.md", "mpc.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert json.loads((tmp_path / "mpc.json").read_text())["rows"][0]["object"] == "A"
    controller = read_record(Path(rows[0]["record"]) / "run.mcap").metadata["controller"]
    assert json.loads(controller["config"])["execution"]["max_reposition_ticks"] == 201
