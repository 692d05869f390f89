"""`unopush study clutter` and `unopush study tool`: their cells, scenes (obstacle layouts, tools), the
clutter measures and the report columns. Pure: no stack is started (the quick studies are in docs)."""

import json

import numpy as np
import pytest
from unopush.bench import study, study_report, study_scenes
from unopush.bench.study_cells import Cell, cell_row
from unopush.bench.study_defs import CIRCLE, STUDIES, scene_label
from unopush.bench.study_sim import START_POSE
from unopush_sim.obstacle_spec import parse_obstacle
from unopush_sim.tool import parse_tool


def _obstacles(scene):
    return [parse_obstacle(scene[i + 1]) for i, a in enumerate(scene) if a == "--obstacle"]


def test_a_clutter_layout_is_seeded_two_on_the_path_ahead_two_beside_it():
    scene = study_scenes.clutter_scene(0, CIRCLE)
    assert scene == study_scenes.clutter_scene(0, CIRCLE) and scene != study_scenes.clutter_scene(1, CIRCLE)
    obstacles = _obstacles(scene)
    assert len(obstacles) == 4
    path = study_scenes.reference_points(CIRCLE)
    off = study_scenes.path_distance_m(np.array([o.pose[:2] for o in obstacles]), path)
    assert off[:2].max() < 0.003, "on the path (its polyline between waypoints)"
    assert ((off[2:] > 0.065) & (off[2:] < 0.125)).all(), "beside it"
    xy = np.array([o.pose[:2] for o in obstacles])
    assert (np.hypot(*(xy - START_POSE[:2]).T) > study_scenes.START_CLEAR_M).all()
    gaps = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))[np.triu_indices(4, 1)]
    assert gaps.min() > study_scenes.MIN_GAP_M
    for o in obstacles:
        size = o.spec.parts[0].size_m
        assert min(size) >= 0.03 and max(size) <= 0.05 and 0.05 <= o.spec.mass_kg <= 0.2


def test_the_reference_of_the_layout_starts_at_the_start_pose():
    path = study_scenes.reference_points(CIRCLE)
    assert np.allclose(path[0], START_POSE[:2]) and abs(np.hypot(*np.ptp(path, axis=0)) / 2 - 0.15 * 2 ** 0.5) < 0.01


def test_path_distance_and_the_deviation_after_the_first_contact():
    path = np.array([[0.0, 0.0], [1.0, 0.0]])
    pts = np.array([[0.5, 0.002], [-0.003, 0.004], [2.0, 0.0]])
    assert np.allclose(study_scenes.path_distance_m(pts, path), [0.002, 0.005, 1.0])
    poses = [{"stamp_s": t, "x": 0.1 * t, "y": y} for t, y in [(0, 0.001), (1, 0.02), (2, 0.004), (3, 0.002)]]
    dev = study_scenes.deviation_after_contact(poses, 0.5, path, end_window_s=1.0)
    assert dev == {"max_dev_after_contact_mm": 20.0, "end_dev_mm": 3.0}
    assert study_scenes.deviation_after_contact(poses, None, path)["max_dev_after_contact_mm"] is None


def test_clutter_metrics_count_contacts_of_this_run_only(tmp_path, monkeypatch):
    from unopush.service import record_reader

    poses = [{"stamp_s": 10.0 + 0.05 * k, "x": 0.0, "y": 0.001 * k} for k in range(40)]
    fake = record_reader.RecordContents(json_messages={"/object/pose/detail": poses})
    monkeypatch.setattr(record_reader, "read_record", lambda path: fake)
    obstacles = [{"first_contact_s": 10.5, "moved_m": 0.02}, {"first_contact_s": None, "moved_m": 0.0},
                 {"first_contact_s": 3.0, "moved_m": 0.0}]  # touched in an earlier run: not this one's
    path = np.array([[0.0, 0.0], [0.0, 0.0001]])  # the last pose (y = 39 mm) is 38.9 mm off it
    row = {"status": "succeeded", "record": str(tmp_path)}
    got = study_scenes.clutter_metrics(row, obstacles, path)
    assert got["obstacles_touched"] == 1 and got["obstacles_moved"] == 1 and got["first_contact_s"] == 0.5
    assert got["max_dev_after_contact_mm"] == pytest.approx(38.9) and got["recovered"] is False


def test_tool_cells_and_their_scenes_parse():
    cells = STUDIES["tool"].quick(["A", "B"])
    assert [(c.object, scene_label(c.scene)) for c in cells] == [
        ("A", "rod (no tool)"), ("B", "rod (no tool)"), ("A", "box:0.04x0.02x0.03"), ("B", "box:0.04x0.02x0.03")]
    for c in STUDIES["tool"].cells(["A"], [0]):
        if c.scene:
            assert parse_tool(c.scene[1]).height_m <= 0.036


def test_rows_of_plain_cells_have_no_scene_column_and_scene_rows_do():
    assert "scene" not in cell_row(Cell("A", 2, 10, 50, 20), "A")
    assert cell_row(Cell("A", 2, 10, 50, 20, scene=("--tool", "box:0.04x0.02x0.03")), "A")["scene"] == [
        "--tool", "box:0.04x0.02x0.03"]


def _clutter_row(obj, mae, touched, recovered):
    row = cell_row(STUDIES["clutter"].place(Cell(obj, 2, 10, 50, 20, CIRCLE)), obj)
    return row | {"status": "succeeded", "mae_mm": mae, "max_error_mm": 3 * mae, "obstacles_touched": touched,
                  "max_dev_after_contact_mm": 4 * mae if touched else None, "recovered": recovered}


def test_the_clutter_table_has_the_contact_columns_and_every_run():
    rows = [_clutter_row("A", 1.0, 2, True), _clutter_row("B", 2.0, 0, False)]
    table = study_report.summarise(STUDIES["clutter"], rows)
    assert [(g["object"], g["runs_with_contact"], g["recovered"], g["mean_max_dev_after_contact_mm"])
            for g in table] == [("A", 1, 1, 4.0), ("B", 0, 0, None)]
    md = study_report.markdown(STUDIES["clutter"], table, rows, {"objects": ["A", "B"]})
    assert "mean_max_dev_after_contact_mm" in md and "Every run:" in md and "| A | 0 | succeeded | 1.00 |" in md
    assert "Not built" not in md


def test_main_places_the_seeds_obstacles_on_the_quick_cells(recorded_study_runs, tmp_path, capsys):
    assert study.main(["clutter", "--quick", "--seeds", "3", "--out", str(tmp_path), "--json"]) == 0
    cells = recorded_study_runs[0][0]
    assert [c.object for c in cells] == ["A", "B"] and all(c.seed == 3 for c in cells)
    assert cells[0].scene == study_scenes.clutter_scene(3, CIRCLE) == cells[1].scene
    result = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert result["rows"][0]["scene"] == list(cells[0].scene) and (tmp_path / "clutter.md").is_file()
