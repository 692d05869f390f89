"""The controller's settings in one value: the MPC, the push execution and the tracking session.

The service's ``controller`` section (``unopush.service.config.ServiceConfig.controller``) is one of
these; each goal then applies its own overrides (``unopush.service.goal_config``). The defaults are
the three configs' own defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from unopush.core.execution import ExecutionConfig
from unopush.core.mpc import MPCConfig
from unopush.core.session import TrackerConfig


@dataclass(frozen=True)
class ControllerConfig:
    mpc: MPCConfig = field(default_factory=MPCConfig)
    execution: ExecutionConfig = field(default_factory=ExecutionConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
