"""FrankaConfig and the table ↔ base frame mapping (pure logic, no robot)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from unopush.core.workspace import Workspace
from unopush.endpoint import DEFAULT_WORKSPACE
from unopush.errors import ConfigError
from unopush.franka.bridge import _ahead
from unopush.franka.config import TablePose, load_config


def test_table_pose_round_trip_and_yaw():
    tp = TablePose(x=0.5, y=0.1, z=0.4, yaw=math.pi / 2)
    assert np.allclose(tp.to_base(np.array([0.1, 0.0, 0.02])), [0.5, 0.2, 0.42])
    p = np.array([0.03, -0.07, 0.02])
    assert np.allclose(tp.to_table(tp.to_base(p)), p)
    assert np.allclose(tp.vec_to_table(np.array([0.0, 1.0, 0.0])), [1.0, 0.0, 0.0])


def test_defaults_are_the_documented_ones():
    c = load_config(host="h")
    assert (c.speed_limit_mps, c.default_speed_mps, c.command_timeout_s, c.state_hz) == (0.1, 0.05, 0.5, 100.0)
    assert 0.1 <= c.relative_dynamics_factor <= 0.3 and c.tool_quat_xyzw == (1.0, 0.0, 0.0, 0.0)


def test_config_file_nested_and_overrides(tmp_path):
    f = tmp_path / "f.json"
    f.write_text(json.dumps({"table_pose": {"z": 0.3}, "workspace": {"x": [-0.1, 0.1]}, "push_height_m": 0.015}))
    c = load_config(f, host="h", push_height_m=None)
    assert c.table_pose.z == 0.3 and c.workspace.x == (-0.1, 0.1) and c.push_height_m == 0.015
    assert c.workspace == Workspace.rectangle((-0.1, 0.1), DEFAULT_WORKSPACE.y)  # y kept from the default


def test_config_file_polygon_workspace(tmp_path):
    f = tmp_path / "f.json"
    tri = [[-0.1, -0.2], [0.15, 0.0], [-0.1, 0.2]]
    f.write_text(json.dumps({"workspace": {"polygon": tri}}))
    c = load_config(f)
    assert c.workspace == Workspace.polygon(tri) and not c.workspace.is_rectangle
    assert c.to_dict()["workspace"] == {"polygon": tri}
    json.dumps(c.to_dict())  # JSON-ready


@pytest.mark.parametrize("data, why", [
    ({"bogus": 1}, "bogus: unknown option"),
    ({"table_pose": {"w": 1}}, "table_pose.w: unknown option"),
    ({"speed_limit_mps": "fast"}, "expected a number"),
    ({"relative_dynamics_factor": 2.0}, "relative_dynamics_factor"),
    ({"default_speed_mps": 0.2}, "default_speed_mps above"),
    ({"workspace": {"x": [0.1, -0.1]}}, "workspace: x: expected .* min < max"),
    ({"workspace": {"z": [0, 1]}}, "workspace: .*keys"),
    ({"workspace": {"polygon": [[0, 0], [0, 1], [1, 0]]}}, "workspace: .*counter-clockwise"),
    ({"workspace": [0, 1]}, "workspace: .*must be an object"),
])
def test_bad_config_is_refused(tmp_path, data, why):
    f = tmp_path / "f.json"
    f.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match=why):
        load_config(f)


def test_lead_point_stops_at_the_next_waypoint():
    wps = [np.array([0.1, 0.0, 0.0]), np.array([0.1, 0.1, 0.0])]
    assert np.allclose(_ahead(np.zeros(3), wps, 0.05), [0.05, 0, 0])
    assert np.allclose(_ahead(np.zeros(3), wps, 0.15), [0.1, 0, 0])  # never past the corner
    assert np.allclose(_ahead(np.array([0.1, 0.0, 0.0]), wps[1:], 1.0), [0.1, 0.1, 0])
