"""calibrate touch against franky-sim (the real libfranka protocol): the tip it reports lands in the
points file that calibrate robot reads. Skipped when franky-sim cannot start."""

from __future__ import annotations

import json
import os
import random
import sys

import pytest
from unopush.calibration.cli import main
from unopush.calibration.robot import load_points

from tests.support.processes import ManagedProcess

pytestmark = pytest.mark.integration
START_TIP = (0.554, 0.0, 0.521)  # franky-sim's start pose in the base frame (tests/franka/conftest.py)


def test_touch_adds_the_reported_tip(tmp_path, capsys):
    host = f"127.0.{random.randint(1, 254)}.{random.randint(1, 254)}"  # libfranka's ports are fixed
    sim = ManagedProcess([sys.executable, "-m", "unopush.franka.simserver", "--host", host], name="franky-sim",
                         ready_timeout_s=90, env={"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")})
    try:
        sim.start()
    except (RuntimeError, TimeoutError) as exc:
        pytest.skip(f"franky-sim could not start: {exc}")
    points = tmp_path / "points.json"
    try:
        for n, xy in enumerate([["0.1", "0.2"], ["-0.1", "0.0"]], start=1):
            assert main(["touch", "--host", host, "--table-xy", *xy, "--points", str(points), "--json"]) == 0
            assert json.loads(capsys.readouterr().out)["count"] == n
    finally:
        sim.stop()
    table, robot = load_points(str(points))
    assert table.tolist() == [[0.1, 0.2, 0.0], [-0.1, 0.0, 0.0]]
    assert robot[0] == pytest.approx(START_TIP, abs=0.01)  # nothing moved the arm in between
