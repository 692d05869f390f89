"""Typed configuration of the control service, with units and defaults; loaded once in ``main()``.

A JSON file (``--config``) overrides the defaults, command-line options override the file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Literal

from unopush.errors import ConfigError
from unopush.protocol import DEFAULT_PREFIX
from unopush.transport.session import ZenohConfig


@dataclass(frozen=True)
class LoopConfig:
    rate_hz: float = 20.0                 # the paper's loop rate
    clock: Literal["wall", "lockstep"] = "wall"
    pose_stale_s: float = 0.3             # wall clock: an older pose stops the pusher and aborts the goal
    lockstep_pose_wait_s: float = 2.0     # lockstep: how long to wait for the pose of a tick (wall s)
    lockstep_clock_timeout_s: float = 5.0  # lockstep: no clock tick for this long aborts the goal (wall s)
    command_timeout_s: float = 1.0        # a command the endpoint does not answer within this aborts
    reoptimise_every: int = 10            # re-optimise GP hyper-parameters every N online updates (0: never)
    # arithmetic of the MPC rollouts; float32 only while the models pass a per-fit check against
    # float64 (unopush.core.gp.PushModels.rollout_kernels), float64 otherwise
    rollout_precision: Literal["float32", "float64"] = "float32"

    @property
    def tick_s(self) -> float:
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class ServiceConfig:
    zenoh: ZenohConfig = field(default_factory=ZenohConfig)
    prefix: str = DEFAULT_PREFIX
    client_id: str = "service"
    loop: LoopConfig = field(default_factory=LoopConfig)
    store_dir: Path = Path("models")      # named models, one JSON file each
    runs_dir: Path = Path("runs")         # one folder per goal: run.mcap, result.json, path.png
    heartbeat_s: float = 1.0
    pose_sources: tuple[str, ...] = ("perception", "truth")  # accepted ObjectPose.source values


def _merge(obj: Any, data: dict[str, Any], where: str) -> Any:
    known = {f.name: f for f in fields(obj)}
    changes: dict[str, Any] = {}
    for key, value in data.items():
        if key not in known:
            raise ConfigError(f"{where}{key}: unknown option")
        current = getattr(obj, key)
        if hasattr(current, "__dataclass_fields__"):
            if not isinstance(value, dict):
                raise ConfigError(f"{where}{key}: must be an object")
            changes[key] = _merge(current, value, f"{where}{key}.")
        elif isinstance(current, Path):
            changes[key] = Path(value)
        elif isinstance(current, tuple):
            changes[key] = tuple(value)
        else:
            if isinstance(current, bool) != isinstance(value, bool) or (
                    isinstance(current, (int, float)) and not isinstance(value, (int, float))):
                raise ConfigError(f"{where}{key}: expected {type(current).__name__}, got {value!r}")
            changes[key] = type(current)(value) if isinstance(current, float) else value
    return replace(obj, **changes)


def load_config(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> ServiceConfig:
    """Defaults ← JSON file ← overrides (nested dicts, same shape as the dataclasses)."""
    config = ServiceConfig()
    if path is not None:
        try:
            data = json.loads(Path(path).read_text())
        except (OSError, ValueError) as exc:
            raise ConfigError(f"cannot read config {path}: {exc}") from exc
        config = _merge(config, data, "")
    if overrides:
        config = _merge(config, overrides, "")
    if config.loop.rate_hz <= 0 or config.loop.pose_stale_s <= 0:
        raise ConfigError("loop.rate_hz and loop.pose_stale_s must be positive")
    if config.loop.rollout_precision not in ("float32", "float64"):
        raise ConfigError("loop.rollout_precision: expected 'float32' or 'float64', "
                          f"got {config.loop.rollout_precision!r}")
    return config
