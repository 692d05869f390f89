"""``unopush calibrate touch``: read the pusher tip from the robot (franky) and add it, with the
table-frame position of the marked point it touches, to a points file of ``calibrate robot``.

The arm is moved by hand (guiding mode); this only reads its state, it never commands motion. The
end-effector frame set in Desk must be the pusher tip, as for the bridge (docs/franka.md). Tested
against franky-sim's server (the libfranka protocol), not against a real arm."""

from __future__ import annotations

from pathlib import Path

from unopush.calibration.files import SCHEMA, read_json
from unopush.errors import ConfigError
from unopush.service.model_store import atomic_write_bytes


def read_tip(host: str) -> list[float]:
    """The end-effector (pusher tip) position in the robot base frame (m)."""
    try:
        import franky
    except ImportError as exc:
        raise ConfigError("calibrate touch needs franky (pip install franky-control)") from exc
    try:
        # reading the state needs no realtime kernel (nothing is commanded)
        robot = franky.Robot(host, realtime_config=franky.RealtimeConfig.Ignore)
        translation = robot.current_cartesian_state.pose.end_effector_pose.translation
    except Exception as exc:  # franky raises its own (network, FCI) errors
        raise ConfigError(f"cannot read the robot state of {host}: {exc}") from exc
    return [float(v) for v in translation]


def add_point(points_file: str | Path, table_xy: list[float], robot_xyz: list[float]) -> int:
    """Append one pair to the points file (created if missing); returns the number of points."""
    import json

    path = Path(points_file)
    doc = read_json(path) if path.exists() else {"schema": SCHEMA, "points": []}
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA or not isinstance(doc.get("points"), list):
        raise ConfigError(f"{path}: not a points file of calibrate robot")
    doc["points"].append({"table": list(table_xy), "robot": robot_xyz})
    atomic_write_bytes(path, (json.dumps(doc, indent=2) + "\n").encode())
    return len(doc["points"])
