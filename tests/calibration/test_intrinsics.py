"""calibrate intrinsics on synthetic chessboard renders of a known camera."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from unopush.calibration.boards import Board
from unopush.calibration.cli import main
from unopush.calibration.files import Intrinsics, read_intrinsics, write_intrinsics
from unopush.calibration.intrinsics import calibrate_intrinsics, image_files
from unopush.errors import ConfigError

from tests.calibration.scene import charuco_image, chessboard_image, rotation

SIZE = (640, 480)
K_TRUE = np.array([[760.0, 0, 322.5], [0, 755.0, 236.0], [0, 0, 1]])
COLS, ROWS, SQUARE = 9, 6, 0.025


@pytest.fixture(scope="module")
def board_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("boards")
    rng = np.random.default_rng(3)
    centre = np.array([(COLS - 1) / 2 * SQUARE, (ROWS - 1) / 2 * SQUARE, 0.0])
    for n in range(12):
        R = rotation(rng.uniform(-0.45, 0.45), rng.uniform(-0.45, 0.45), rng.uniform(-0.3, 0.3))
        t = np.array([rng.uniform(-0.03, 0.03), rng.uniform(-0.02, 0.02), rng.uniform(0.38, 0.5)]) - R @ centre
        cv2.imwrite(str(folder / f"view{n:02d}.png"), chessboard_image(K_TRUE, R, t, COLS, ROWS, SQUARE, SIZE, rng))
    cv2.imwrite(str(folder / "zz_blank.png"), np.full(SIZE[::-1], 128, np.uint8))  # no board: skipped
    return folder


def test_focal_within_one_percent(board_folder):
    result = calibrate_intrinsics(image_files([board_folder]), Board("chessboard", COLS, ROWS, SQUARE).validate())
    i = result.intrinsics
    assert abs(i.fx / K_TRUE[0, 0] - 1) < 0.01 and abs(i.fy / K_TRUE[1, 1] - 1) < 0.01, i.camera_matrix
    assert abs(i.cx - K_TRUE[0, 2]) < 3 and abs(i.cy - K_TRUE[1, 2]) < 3, i.camera_matrix
    assert i.rms_px < 0.3 and (i.width, i.height) == SIZE
    assert [p.name for p in result.skipped] == ["zz_blank.png"] and len(result.used) == 12


def test_charuco_focal_within_one_percent(tmp_path):
    board = Board("charuco", 7, 5, 0.03, 0.022, "DICT_5X5_100").validate()
    charuco = cv2.aruco.CharucoBoard((7, 5), 0.03, 0.022, cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_5X5_100))
    rng = np.random.default_rng(5)
    centre = np.array([3.5 * 0.03, 2.5 * 0.03, 0.0])
    for n in range(10):
        R = rotation(rng.uniform(-0.45, 0.45), rng.uniform(-0.45, 0.45), rng.uniform(-0.3, 0.3))
        t = np.array([rng.uniform(-0.03, 0.03), rng.uniform(-0.02, 0.02), rng.uniform(0.4, 0.5)]) - R @ centre
        cv2.imwrite(str(tmp_path / f"c{n:02d}.png"), charuco_image(K_TRUE, R, t, charuco, SIZE, rng))
    i = calibrate_intrinsics(image_files([tmp_path]), board).intrinsics
    assert abs(i.fx / K_TRUE[0, 0] - 1) < 0.01 and abs(i.fy / K_TRUE[1, 1] - 1) < 0.01, i.camera_matrix
    assert i.rms_px < 0.5


def test_cli_writes_versioned_yaml(board_folder, tmp_path, capsys):
    out = tmp_path / "camera.yaml"
    assert main(["intrinsics", str(board_folder), "--cols", str(COLS), "--rows", str(ROWS),
                 "--square-m", str(SQUARE), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    text = out.read_text()
    assert text.startswith("%YAML") and "schema: 1" in text and "rms_reprojection_error_px" in text
    i = read_intrinsics(out)
    assert i.fx == pytest.approx(summary["fx"], abs=1e-3) and i.rms_px == pytest.approx(summary["rms_px"], abs=1e-4)
    assert i.distortion.shape == (5,)


def test_yaml_round_trip_and_refusals(tmp_path):
    K = np.array([[600.0, 0, 319.5], [0, 601.0, 239.5], [0, 0, 1]])
    write_intrinsics(tmp_path / "c.yaml", Intrinsics(K, np.array([0.1, -0.05, 0, 0, 0.01]), 640, 480, 0.2))
    back = read_intrinsics(tmp_path / "c.yaml")
    assert np.allclose(back.camera_matrix, K) and back.distortion[0] == pytest.approx(0.1) and back.rms_px == 0.2
    assert not list(tmp_path.glob(".*.tmp"))  # the atomic write left no temp file
    (tmp_path / "bad.yaml").write_text("%YAML:1.0\n---\nschema: 2\n")
    with pytest.raises(ConfigError, match="schema"):
        read_intrinsics(tmp_path / "bad.yaml")
    with pytest.raises(ConfigError, match="not found"):
        read_intrinsics(tmp_path / "missing.yaml")


def test_too_few_views_is_an_error(tmp_path):
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((48, 64), np.uint8))
    with pytest.raises(ConfigError, match="found in 0 of 1"):
        calibrate_intrinsics(image_files([tmp_path]), Board("chessboard", COLS, ROWS, SQUARE))
