"""The named studies' tables, markdown and progress on fake rows (pure, no processes)."""

import io
import json

import matplotlib.pyplot as plt
from unopush.bench import study_report
from unopush.bench.study_cells import Cell, cell_row
from unopush.bench.study_defs import STUDIES
from unopush.bench.study_named import Progress, split_cells, write_outputs


def _row(obj, setting, n, mae, status="succeeded", seed=0):
    row = cell_row(Cell(obj, setting, n, 50, 20, seed=seed), obj)
    row.update(status=status, mae_mm=mae, reason="" if status == "succeeded" else "lost the object")
    return row


ROWS = [_row("A", 1, 10, 8.0), _row("B", 1, 10, 6.0), _row("A", 2, 10, 5.0), _row("B", 2, 10, None, "aborted"),
        _row("C", 2, 10, 9.0, "failed")]


def test_groups_count_runs_and_completed_and_average_only_completed_runs():
    table = study_report.summarise(STUDIES["settings"], ROWS)
    assert [(g["setting"], g["N"], g["runs"], g["completed"], g["aborted"]) for g in table] == \
        [(1, 10, 2, 2, 0), (2, 10, 3, 1, 1)]
    assert table[0]["mean_mae_mm"] == 7.0 and table[0]["sd_mae_mm"] == 1.414
    assert table[1]["mean_mae_mm"] == 5.0 and table[1]["sd_mae_mm"] is None
    assert table[0]["paper_mae_mm"] == 8.28 and table[1]["paper_mae_mm"] == 5.53


def test_a_group_with_no_completed_run_has_no_mean_but_is_listed():
    table = study_report.summarise(STUDIES["settings"], [_row("A", 3, 5, None, "aborted")])
    assert table == [{"setting": 3, "N": 5, "runs": 1, "completed": 0, "aborted": 1, "mean_mae_mm": None,
                      "sd_mae_mm": None, "min_mae_mm": None, "max_mae_mm": None, "paper_mae_mm": 7.16}]


def test_markdown_puts_the_paper_beside_ours_and_lists_runs_not_completed():
    study = STUDIES["settings"]
    md = study_report.markdown(study, study_report.summarise(study, ROWS), ROWS,
                               {"command": "unopush study settings --quick", "seeds": [0], "objects": ["A", "B"]})
    assert "| 1 | 10 | 2 | 2 | 7.00 | 1.41 | 6.00–8.00 | 8.28 |" in md
    assert "| 2 | 10 | 3 | 1 | 5.00 | – | 5.00–5.00 | 5.53 |" in md
    assert "- B circle #2 N=10 Q=50 L=20 seed 0: aborted (lost the object)" in md
    assert "- C circle #2 N=10 Q=50 L=20 seed 0: failed" in md
    assert "Not built" not in md  # clutter and tool are built now


def test_baseline_and_letters_group_by_shape():
    square = cell_row(Cell("A", 2, 10, 50, 20, {"kind": "square", "side_m": 0.3}), "A") | {"status": "succeeded",
                                                                                          "mae_mm": 4.0}
    letter = cell_row(Cell("A", 2, 10, 50, 20, {"kind": "letter", "letter": "R"}), "A") | {"status": "succeeded",
                                                                                           "mae_mm": 3.0}
    base = study_report.summarise(STUDIES["baseline"], [square])
    assert base[0]["shape"] == "square" and base[0]["paper_mae_mm"] == 5.42
    assert "Bauza et al. 2018" in study_report.markdown(STUDIES["baseline"], base, [square], {})
    letters = study_report.summarise(STUDIES["letters"], [letter])
    assert (letters[0]["object"], letters[0]["shape"], letters[0]["paper_mae_mm"]) == ("A", "R", None)


def test_full_and_quick_cell_counts():
    objs = ["A", "B", "C", "D"]
    counts = {name: (len(s.cells(objs, [0, 1, 2])), len(s.quick(objs))) for name, s in STUDIES.items()}
    assert counts == {"settings": (192, 2), "mpc": (180, 3), "baseline": (24, 2), "letters": (48, 2),
                      "generalise": (12, 2), "clutter": (12, 2), "tool": (36, 4)}


def test_split_keeps_cells_of_one_learned_model_together_and_covers_every_cell():
    cells = STUDIES["settings"].cells(["A", "B"], [0, 1])
    parts = split_cells(cells, 3)
    assert sorted(i for p in parts for i in p) == list(range(len(cells)))
    for part in parts:
        keys = {(cells[i].seed, cells[i].N) for i in part}
        assert all(sum((cells[j].seed, cells[j].N) == k for j in part) == 8 for k in keys)
    assert split_cells(cells[:1], 4) == [[0]]


def test_split_halves_one_learned_model_so_no_stack_stays_idle():
    cells = STUDIES["generalise"].cells([f"o{k}.json" for k in range(5)], [0])
    parts = split_cells(cells, 2)
    assert parts == [[0, 1, 2], [3, 4]]
    assert sorted(len(p) for p in split_cells(cells, 4)) == [1, 1, 1, 2]
    assert split_cells(cells, 1) == [[0, 1, 2, 3, 4]]


def test_progress_prints_plain_lines_with_eta_when_not_a_terminal():
    ticks = iter([0.0, 10.0, 30.0])
    out = io.StringIO()
    progress = Progress(3, out, clock=lambda: next(ticks))
    progress.row(ROWS[0])
    progress.row(ROWS[3])
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("1/3 runs, 10 s elapsed, ETA 20 s")
    assert lines[1].startswith("2/3 runs, 30 s elapsed, ETA 15 s") and "aborted" in lines[1]


def test_outputs_of_fake_letter_rows_are_json_markdown_and_both_figures(tmp_path):
    record = tmp_path / "runs" / "study-1"
    record.mkdir(parents=True)
    plt.imsave(record / "path.png", [[0.0, 1.0], [1.0, 0.0]])
    rows = [cell_row(Cell("A", 2, 10, 50, 20, {"kind": "letter", "letter": x}), "A") for x in ("R", "I")]
    rows[0].update(status="succeeded", mae_mm=3.0, record=str(record))
    rows[1].update(status="aborted", mae_mm=None, reason="object left the workspace")
    result = write_outputs(STUDIES["letters"], rows, {"command": "t", "seeds": [0], "objects": ["A"]}, tmp_path)
    assert [(g["shape"], g["runs"], g["completed"]) for g in result["table"]] == [("R", 1, 1), ("I", 1, 0)]
    assert json.loads((tmp_path / "letters.json").read_text())["table"] == result["table"]
    assert "aborted (object left the workspace)" in (tmp_path / "letters.md").read_text()
    for png in ("letters.png", "letters-paths.png"):
        assert (tmp_path / png).read_bytes().startswith(b"\x89PNG")
