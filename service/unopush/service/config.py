"""Typed configuration of the control service, with units and defaults; loaded once in ``main()``.

A JSON file (``--config``) overrides the defaults, command-line options override the file.
The ``controller`` section reaches the core's ``MPCConfig``, ``ExecutionConfig`` and
``TrackerConfig``; each goal applies its own overrides on top (``unopush.service.goal_config``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from unopush.core.controller_config import ControllerConfig
from unopush.errors import ConfigError
from unopush.protocol import DEFAULT_PREFIX
from unopush.transport.session import ZenohConfig
from unopush.typed_config import merge, read_json


@dataclass(frozen=True)
class LoopConfig:
    rate_hz: float = 20.0                 # the paper's loop rate
    clock: Literal["wall", "lockstep"] = "wall"
    pose_stale_s: float = 0.3             # wall clock: an older pose stops the pusher and aborts the goal
    lockstep_pose_wait_s: float = 2.0     # lockstep: how long to wait for the pose of a tick (wall s)
    # lockstep pose dropouts (unopush.service.pose_dropout): ticks without their pose first reuse the
    # last pose, then the pusher backs off away from the object and waits, then the goal aborts
    pose_hold_ticks: int = 5              # ticks that reuse the last pose
    pose_backoff_ticks: int = 15          # further ticks backed off, waiting for a pose, before the abort
    pose_backoff_m: float = 0.03          # m, straight away from the object's last position, at travel speed
    occlusion_radius_m: float = 0.15      # m: a pusher this close to the object's centre probably hides its tag
    lockstep_clock_timeout_s: float = 5.0  # lockstep: no clock tick for this long aborts the goal (wall s)
    command_timeout_s: float = 1.0        # a command the endpoint does not answer within this aborts
    reoptimise_every: int = 10            # re-optimise GP hyper-parameters every N online updates (0: never)
    # arithmetic of the MPC rollouts; float32 only while the models pass a per-fit check against
    # float64 (unopush.core.gp.PushModels.rollout_kernels), float64 otherwise
    rollout_precision: Literal["float32", "float64"] = "float32"
    # wall clock: each phase's ticks fall in step with the pose stream, this long after a pose arrived
    # (the tick sees a fresh pose and wakes between the camera's frames, not during their render/detection)
    align_ticks_to_poses: bool = True
    pose_phase_offset_s: float = 0.01
    # process settings of `unopush serve` (unopush.service.process_tuning): how long a thread may hold
    # the GIL before the event loop gets it (s; Python's default 0.005), and glibc's malloc arenas (0: default)
    gil_switch_interval_s: float = 0.001
    malloc_arena_max: int = 2

    @property
    def tick_s(self) -> float:
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class ServiceConfig:
    # without shared memory: the service's messages are small but for its goal-status list and results
    # (a few KB), and the first one over 3 KB stepped its resident memory and the router's by a 16 MiB
    # pool mid-run (the soak's step at goal ~50; docs/reliability.md)
    zenoh: ZenohConfig = field(default_factory=lambda: ZenohConfig(shared_memory=False))
    prefix: str = DEFAULT_PREFIX
    client_id: str = "service"
    loop: LoopConfig = field(default_factory=LoopConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    store_dir: Path = Path("models")      # named models, one JSON file each
    runs_dir: Path = Path("runs")         # one folder per goal: run.mcap, result.json, path.png
    heartbeat_s: float = 1.0
    pose_sources: tuple[str, ...] = ("perception", "truth")  # accepted ObjectPose.source values


# controller options every goal sets itself (unopush.service.goal_config.goal_controller): a value in
# the config would have no effect, so it is refused with what sets it instead
SET_PER_GOAL: dict[str, str] = {
    "controller.mpc.horizon": "the goal's mpc.horizon",
    "controller.mpc.samples": "the goal's mpc.samples",
    "controller.mpc.kernel_precision": "loop.rollout_precision",
    "controller.execution.speed_mps": "the goal's speed_mps",
    "controller.execution.tick_s": "loop.rate_hz",
    "controller.execution.workspace": "the endpoint's workspace (its status)",
}
MPC_COSTS = ("progress", "paper")


def load_config(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> ServiceConfig:
    """Defaults ← JSON file ← overrides (nested dicts, same shape as the dataclasses)."""
    config = ServiceConfig()
    for layer in ([read_json(path)] if path is not None else []) + ([overrides] if overrides else []):
        _refuse_set_per_goal(layer)
        config = merge(config, layer)
    if config.loop.rate_hz <= 0 or config.loop.pose_stale_s <= 0:
        raise ConfigError("loop.rate_hz and loop.pose_stale_s must be positive")
    if not 0.0 <= config.loop.pose_phase_offset_s < config.loop.tick_s:
        raise ConfigError(f"loop.pose_phase_offset_s must be in [0, {config.loop.tick_s}) s (one tick)")
    if not 0 < config.loop.gil_switch_interval_s <= 0.1 or config.loop.malloc_arena_max < 0:
        raise ConfigError("loop.gil_switch_interval_s must be in (0, 0.1] s and loop.malloc_arena_max >= 0")
    if config.controller.mpc.cost not in MPC_COSTS:
        raise ConfigError(f"controller.mpc.cost: expected one of {MPC_COSTS}, got {config.controller.mpc.cost!r}")
    return config


def _refuse_set_per_goal(layer: Any) -> None:
    missing = object()
    for dotted, source in SET_PER_GOAL.items():
        node = layer
        for part in dotted.split("."):
            node = node.get(part, missing) if isinstance(node, dict) else missing
            if node is missing:
                break
        else:
            raise ConfigError(f"{dotted}: not a service option, set by {source}")
