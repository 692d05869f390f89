"""``unopush calibrate robot``: the table frame in the robot base frame from touched points.

The pusher tip touches marked table points whose table-frame positions are known; the robot reports
the tip in its base frame. The fit is the Franka bridge's own model (``TablePose``): a yaw about base
z, an x-y translation and a z offset, i.e. the table is taken as level in the base frame. The planar
part is the closed-form least-squares rotation + translation (2D Kabsch) of the x-y pairs; z is the
mean offset. A full 3D Kabsch fit is reported too, only for its tilt: a table tilted by more than a
fraction of a degree shows up there (and as z residuals) and should be levelled, since the bridge
cannot represent a tilt.

Points file (JSON)::

    {"schema": 1, "points": [{"table": [0.1, 0.2], "robot": [0.61, 0.19, 0.021]}, ...]}

``table`` is ``[x, y]`` or ``[x, y, z]`` (z defaults to 0, the table surface), ``robot`` ``[x, y, z]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from unopush.calibration.files import SCHEMA, read_json
from unopush.errors import ConfigError

MIN_POINTS = 3
MIN_SPREAD_M = 0.02  # the points must span at least this much in their narrower direction


@dataclass(frozen=True)
class RobotResult:
    x: float
    y: float
    z: float
    yaw: float
    residuals_mm: list[float]    # 3D, per point
    rms_mm: float
    max_mm: float
    tilt_deg: float              # of the table plane in the base frame, from the 3D Kabsch fit

    def table_pose(self) -> dict[str, float]:
        """The Franka bridge's ``table_pose`` (``unopush.franka.config.TablePose`` fields)."""
        return {"x": self.x, "y": self.y, "z": self.z, "yaw": self.yaw}


def load_points(path: str) -> tuple[np.ndarray, np.ndarray]:
    """(table Nx3, robot Nx3) of a points file."""
    doc = read_json(path)
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise ConfigError(f"{path}: a JSON object with \"schema\": {SCHEMA} expected")
    table, robot = [], []
    for i, pt in enumerate(doc.get("points") or []):
        try:
            t = [float(v) for v in pt["table"]]
            r = [float(v) for v in pt["robot"]]
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"{path}: points[{i}] needs table [x, y(, z)] and robot [x, y, z]") from exc
        if len(t) == 2:
            t.append(0.0)
        if len(t) != 3 or len(r) != 3 or not all(map(math.isfinite, t + r)):
            raise ConfigError(f"{path}: points[{i}]: table [x, y(, z)] and robot [x, y, z], finite")
        table.append(t)
        robot.append(r)
    return np.array(table).reshape(-1, 3), np.array(robot).reshape(-1, 3)


def fit_table_pose(table: np.ndarray, robot: np.ndarray) -> RobotResult:
    """Least-squares yaw, x, y, z with ``robot ≈ Rz(yaw) · table + (x, y, z)``."""
    if len(table) < MIN_POINTS:
        raise ConfigError(f"{len(table)} points given, at least {MIN_POINTS} are needed")
    spread = np.linalg.svd(table[:, :2] - table[:, :2].mean(axis=0), compute_uv=False)
    if spread[-1] / math.sqrt(len(table)) < MIN_SPREAD_M / 2:
        raise ConfigError("the table points are (nearly) on one line; touch points spread over the table")
    a, b = table[:, :2] - table[:, :2].mean(axis=0), robot[:, :2] - robot[:, :2].mean(axis=0)
    yaw = math.atan2(float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])), float(np.sum(a * b)))
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    xy = robot[:, :2].mean(axis=0) - R @ table[:, :2].mean(axis=0)
    z = float(np.mean(robot[:, 2] - table[:, 2]))
    predicted = np.hstack([table[:, :2] @ R.T + xy, table[:, 2:] + z])
    res = 1000 * np.linalg.norm(robot - predicted, axis=1)
    return RobotResult(float(xy[0]), float(xy[1]), z, yaw, [float(v) for v in res], float(np.sqrt(np.mean(res ** 2))),
                       float(res.max()), _tilt_deg(table, robot))


def _tilt_deg(table: np.ndarray, robot: np.ndarray) -> float:
    """The angle between table z and base z of the full 3D rigid fit (Kabsch)."""
    a, b = table - table.mean(axis=0), robot - robot.mean(axis=0)
    u, _, vt = np.linalg.svd(a.T @ b)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    R = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return math.degrees(math.acos(min(1.0, abs(float(R[2, 2])))))
