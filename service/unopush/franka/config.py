"""Typed configuration of the Franka bridge: one object with units and defaults, built once in
``cli.main`` from an optional JSON file (``--config``) and the command line.

Frames: the *table frame* of the contract (x, y on the table surface, z up, metres) is placed in the
robot *base frame* by ``table_pose`` (x, y, z of the table-frame origin in the base frame and the
yaw of its x axis about base z). ``z`` is the height of the table surface in the base frame."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from unopush.core.workspace import Workspace
from unopush.endpoint.guard import DEFAULT_WORKSPACE
from unopush.errors import ConfigError
from unopush.protocol import DEFAULT_PREFIX
from unopush.transport.session import DEFAULT_ENDPOINT
from unopush.typed_config import merge, read_json


@dataclass(frozen=True)
class TablePose:
    """Pose of the table frame in the robot base frame (m, m, m, rad). Measure it on the real cell."""

    x: float = 0.50
    y: float = 0.0
    z: float = 0.0
    yaw: float = 0.0

    def to_base(self, p_table: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        x, y, z = (float(v) for v in p_table)
        return np.array([self.x + c * x - s * y, self.y + s * x + c * y, self.z + z])

    def to_table(self, p_base: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy, dz = (float(p_base[0]) - self.x, float(p_base[1]) - self.y, float(p_base[2]) - self.z)
        return np.array([c * dx + s * dy, -s * dx + c * dy, dz])

    def vec_to_table(self, v_base: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([c * v_base[0] + s * v_base[1], -s * v_base[0] + c * v_base[1], v_base[2]])


@dataclass(frozen=True)
class FrankaConfig:
    host: str = "172.16.0.2"                 # FCI address of the robot (or a franky-sim loopback address)
    connect: str = DEFAULT_ENDPOINT           # Zenoh router endpoint
    prefix: str = DEFAULT_PREFIX
    table_pose: TablePose = field(default_factory=TablePose)
    push_height_m: float = 0.02               # pusher tip above the table surface while pushing
    retract_m: float = 0.10                   # "safe": lift by this much above the push height
    pusher_radius_m: float = 0.01             # reported to the service (geometry of the tool)
    workspace: Workspace = DEFAULT_WORKSPACE   # allowed tip positions, table frame, m
    speed_limit_mps: float = 0.10             # commands faster than this are refused
    default_speed_mps: float = 0.05           # the paper's pushing speed; used for "safe"
    max_path_length_m: float = 20.0
    relative_dynamics_factor: float = 0.2     # franky's velocity/acceleration/jerk scale, 0.1-0.3 is smooth
    command_timeout_s: float = 0.5            # wall time without an accepted command while moving -> stop (0: off)
    state_hz: float = 100.0                   # ee/state rate and robot-thread cycle
    stream_hz: float = 50.0                   # rate of Cartesian pose targets while moving
    lead_m: float = 0.004                     # targets lead the reference by this much along the path (smoothness)
    hold_lead_m: float = 0.01                 # the reference waits while the tip trails it by more than this
    max_tracking_error_m: float = 0.03        # measured pose this far from the reference -> stop with a fault
    corner_tol_m: float = 0.0015              # a sharp corner counts as reached within this distance
    arrive_tol_m: float = 0.001               # "done" once the tip is this close to the last point
    arrive_speed_mps: float = 0.005           # ... and slower than this (settled)
    tool_quat_xyzw: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)  # base frame: tool z points down
    lease_token_grace_s: float = 2.0
    connect_timeout_s: float = 20.0           # wall time to wait for the first robot connection before READY
    reconnect_period_s: float = 2.0           # retry period after a failed connection or recovery

    def validate(self) -> FrankaConfig:
        pos = {"speed_limit_mps": self.speed_limit_mps, "default_speed_mps": self.default_speed_mps,
               "state_hz": self.state_hz, "stream_hz": self.stream_hz, "relative_dynamics_factor":
               self.relative_dynamics_factor, "max_path_length_m": self.max_path_length_m,
               "max_tracking_error_m": self.max_tracking_error_m, "hold_lead_m": self.hold_lead_m,
               "corner_tol_m": self.corner_tol_m, "arrive_tol_m": self.arrive_tol_m}
        for name, v in pos.items():
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be positive, got {v}")
        if self.relative_dynamics_factor > 1.0:
            raise ConfigError("relative_dynamics_factor must be in (0, 1]")
        if self.default_speed_mps > self.speed_limit_mps:
            raise ConfigError("default_speed_mps above speed_limit_mps")
        if self.retract_m < 0 or self.command_timeout_s < 0 or self.lead_m < 0:
            raise ConfigError("retract_m, command_timeout_s and lead_m must not be negative")
        if abs(np.linalg.norm(self.tool_quat_xyzw) - 1.0) > 1e-6:
            raise ConfigError("tool_quat_xyzw must be a unit quaternion")
        return self

    def to_dict(self) -> dict[str, Any]:
        """The configuration as JSON-ready values, the workspace in its config-file shape."""
        return {**asdict(self), "workspace": self.workspace.to_dict()}


def workspace_option(value: Any, current: Workspace) -> Workspace:
    """The ``workspace`` of a config file: ``{"x": [min, max], "y": [min, max]}`` (either key alone
    keeps the other of a rectangular ``current``) or ``{"polygon": [[x, y], ...]}`` (counter-clockwise)."""
    if isinstance(value, dict) and "polygon" not in value and current.is_rectangle:
        value = {**current.to_dict(), **value}
    try:
        return Workspace.from_dict(value)
    except ValueError as exc:
        raise ConfigError(f"workspace: {exc}") from exc


def load_config(path: str | Path | None = None, **overrides: Any) -> FrankaConfig:
    """Defaults, then the JSON file (same field names, nested ``table_pose``, ``workspace`` as in
    :func:`workspace_option`), then the non-None ``overrides`` (from the command line)."""
    cfg = FrankaConfig()
    if path is not None:
        data = read_json(path)
        if isinstance(data, dict) and "workspace" in data:
            data = dict(data)
            cfg = replace(cfg, workspace=workspace_option(data.pop("workspace"), cfg.workspace))
        cfg = merge(cfg, data)
    cfg = replace(cfg, **{k: v for k, v in overrides.items() if v is not None})
    return cfg.validate()
