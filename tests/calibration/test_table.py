"""calibrate table on synthetic renders of tags lying flat at known table positions."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
from unopush.calibration.cli import main
from unopush.calibration.files import Intrinsics, read_table, write_intrinsics
from unopush.calibration.table import solve_table
from unopush.calibration.tags import load_layout
from unopush.errors import ConfigError

from tests.calibration.scene import rotation, tags_on_table

SIZE = (640, 480)
K = np.array([[610.0, 0, 319.5], [0, 610.0, 239.5], [0, 0, 1]])
TAGS = [{"id": 10, "x": -0.16, "y": 0.11, "yaw": 0.0, "size_m": 0.06},
        {"id": 11, "x": 0.17, "y": 0.10, "yaw": 1.2, "size_m": 0.06},
        {"id": 12, "x": 0.15, "y": -0.12, "yaw": -2.0, "size_m": 0.05},
        {"id": 13, "x": -0.14, "y": -0.11, "yaw": 3.0, "size_m": 0.05}]


def true_pose() -> np.ndarray:
    """A camera 0.75 m above the table, looking down at its origin, tilted and turned."""
    T = np.eye(4)
    T[:3, :3] = rotation(0.12, -0.08, 0.0) @ np.diag([1.0, -1.0, -1.0]) @ rotation(0, 0, 0.4)
    axis = T[:3, 2]
    T[:3, 3] = -axis * (0.75 / -axis[2])
    return T


def layout_file(path, tags=TAGS) -> str:
    path.write_text(json.dumps({"schema": 1, "family": "tag36h11", "tags": tags}))
    return str(path)


def pose_errors(T: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """(position error mm, rotation error deg)."""
    dR = T[:3, :3] @ truth[:3, :3].T
    angle = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(dR) - 1) / 2))))
    return 1000 * float(np.linalg.norm(T[:3, 3] - truth[:3, 3])), angle


def test_pose_within_2mm_and_half_degree(tmp_path):
    truth = true_pose()
    img = tags_on_table(K, truth, TAGS, SIZE, np.random.default_rng(1))
    result = solve_table([img], load_layout(layout_file(tmp_path / "tags.json")), Intrinsics(K, np.zeros(0), *SIZE))
    pos_mm, rot_deg = pose_errors(result.calibration.table_from_camera, truth)
    assert pos_mm < 2.0 and rot_deg < 0.5, (pos_mm, rot_deg)
    assert sorted(result.per_tag_mm) == [10, 11, 12, 13] and result.rms_mm < 0.5 and result.max_mm < 1.0
    assert result.reprojection_rms_px < 0.5


def test_one_tag_is_enough_and_a_misplaced_tag_shows_in_the_residuals(tmp_path):
    truth = true_pose()
    img = tags_on_table(K, truth, TAGS[:1], SIZE, np.random.default_rng(2))
    intr = Intrinsics(K, np.zeros(0), *SIZE)
    one = solve_table([img], load_layout(layout_file(tmp_path / "one.json", TAGS[:1])), intr)
    pos_mm, rot_deg = pose_errors(one.calibration.table_from_camera, truth)
    assert pos_mm < 10.0 and rot_deg < 1.0, (pos_mm, rot_deg)  # one small tag constrains the camera less
    img4 = tags_on_table(K, truth, TAGS, SIZE, np.random.default_rng(3))
    wrong = [*TAGS[:3], {**TAGS[3], "x": TAGS[3]["x"] + 0.02}]  # measured 20 mm off
    bad = solve_table([img4], load_layout(layout_file(tmp_path / "bad.json", wrong)), intr)
    assert bad.max_mm > 5.0 and max(bad.per_tag_mm, key=bad.per_tag_mm.get) == 13, bad.per_tag_mm


def test_cli_writes_what_the_camera_endpoint_reads(tmp_path, capsys):
    truth = true_pose()
    cv2.imwrite(str(tmp_path / "view.png"), tags_on_table(K, truth, TAGS, SIZE, np.random.default_rng(4)))
    write_intrinsics(tmp_path / "camera.yaml", Intrinsics(K, np.zeros(5), *SIZE))
    out = tmp_path / "table.json"
    assert main(["table", str(tmp_path / "view.png"), "--intrinsics", str(tmp_path / "camera.yaml"),
                 "--layout", layout_file(tmp_path / "tags.json"), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    doc = json.loads(out.read_text())
    assert doc["schema"] == 1 and len(doc["table_from_camera"]) == 16 and doc["table_height_m"] == 0.0
    assert doc["residuals_mm"]["rms"] == summary["rms_mm"] and doc["tags_used"] == [10, 11, 12, 13]
    pos_mm, rot_deg = pose_errors(read_table(out).table_from_camera, truth)
    assert pos_mm < 2.0 and rot_deg < 0.5


def test_no_known_tag_is_an_error(tmp_path):
    img = tags_on_table(K, true_pose(), TAGS[:1], SIZE, np.random.default_rng(5))
    other = [{**TAGS[1], "id": 99}]
    with pytest.raises(ConfigError, match="none of the tags"):
        solve_table([img], load_layout(layout_file(tmp_path / "t.json", other)), Intrinsics(K, np.zeros(0), *SIZE))
    (tmp_path / "fam.json").write_text(json.dumps({"schema": 1, "family": "tagStandard41h12", "tags": TAGS}))
    with pytest.raises(ConfigError, match="no cv2.aruco dictionary"):
        load_layout(str(tmp_path / "fam.json"))
