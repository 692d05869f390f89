"""calibrate robot: the table frame in the robot base frame from noisy touched points."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from unopush.calibration.cli import main
from unopush.calibration.robot import fit_table_pose
from unopush.errors import ConfigError
from unopush.franka.config import TablePose, load_config

TRUE = TablePose(x=0.48, y=-0.07, z=0.031, yaw=0.35)
TABLE_POINTS = np.array([[-0.15, -0.2, 0], [0.15, -0.2, 0], [0.15, 0.2, 0], [-0.15, 0.2, 0], [0.0, 0.0, 0],
                         [0.05, -0.1, 0]])


def touched(noise_m: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.array([TRUE.to_base(p) for p in TABLE_POINTS]) + rng.normal(0, noise_m, TABLE_POINTS.shape)


def test_fit_within_half_a_millimetre_on_noisy_points():
    result = fit_table_pose(TABLE_POINTS, touched(0.0003))
    fitted = TablePose(result.x, result.y, result.z, result.yaw)
    # the fitted frame maps every table point within 0.5 mm of where the true one does
    worst = max(np.linalg.norm(fitted.to_base(p) - TRUE.to_base(p)) for p in TABLE_POINTS)
    assert 1000 * worst < 0.5, worst
    assert abs(math.degrees(result.yaw - TRUE.yaw)) < 0.1
    assert 0.1 < result.rms_mm < 1.0 and len(result.residuals_mm) == len(TABLE_POINTS)
    assert result.tilt_deg < 0.3


def test_exact_points_give_the_pose_and_a_tilt_shows():
    result = fit_table_pose(TABLE_POINTS, touched(0.0))
    assert (result.x, result.y, result.z, result.yaw) == pytest.approx((TRUE.x, TRUE.y, TRUE.z, TRUE.yaw), abs=1e-9)
    assert result.max_mm < 1e-6
    tilted = touched(0.0)
    tilted[:, 2] += 0.02 * TABLE_POINTS[:, 0]  # 20 mm per metre along table x: about 1.1 degrees
    assert fit_table_pose(TABLE_POINTS, tilted).tilt_deg == pytest.approx(math.degrees(math.atan(0.02)), abs=0.05)


def test_too_few_or_collinear_points_are_refused():
    with pytest.raises(ConfigError, match="at least 3"):
        fit_table_pose(TABLE_POINTS[:2], touched(0.0)[:2])
    line = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0.0005, 0]])
    with pytest.raises(ConfigError, match="one line"):
        fit_table_pose(line, np.array([TRUE.to_base(p) for p in line]))


def test_cli_writes_the_bridge_table_pose(tmp_path, capsys):
    robot = touched(0.0002)
    points = [{"table": p[:2].tolist(), "robot": r.tolist()} for p, r in zip(TABLE_POINTS, robot, strict=True)]
    (tmp_path / "points.json").write_text(json.dumps({"schema": 1, "points": points}))
    franka = tmp_path / "franka.json"
    franka.write_text(json.dumps({"push_height_m": 0.015}))
    out = tmp_path / "robot.json"
    assert main(["robot", "--points", str(tmp_path / "points.json"), "--out", str(out),
                 "--franka-config", str(franka), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    doc = json.loads(out.read_text())
    assert doc["schema"] == 1 and set(doc["table_pose"]) == {"x", "y", "z", "yaw"}
    assert doc["rms_mm"] == summary["rms_mm"] and len(doc["residuals_mm"]) == len(points)
    cfg = load_config(franka)  # the bridge reads the updated config, its other fields kept
    assert cfg.push_height_m == 0.015
    assert (cfg.table_pose.x, cfg.table_pose.y, cfg.table_pose.yaw) == pytest.approx((TRUE.x, TRUE.y, TRUE.yaw),
                                                                                      abs=5e-4)
