"""The metadata records of a run record (docs/records.md): the goal, the versions, the service's and the
goal's controller configuration, the endpoint, and where the models came from."""

from __future__ import annotations

import dataclasses
import functools
import json
import platform
import time
from importlib import metadata as package_metadata
from typing import TYPE_CHECKING, Any

from unopush import __version__

if TYPE_CHECKING:
    from unopush.core.workspace import Workspace
    from unopush.protocol import Goal
    from unopush.service.context import GoalContext
    from unopush.service.goal_config import GoalController


def dumps_values(values: dict[str, Any]) -> dict[str, str]:
    """MCAP metadata values are strings: strings as they are, everything else as JSON."""
    return {k: v if isinstance(v, str) else json.dumps(v, default=str) for k, v in values.items()}


@functools.cache
def versions() -> dict[str, str]:
    """The versions a record is made with (looked up once per process)."""
    out = {"unopush": __version__, "python": platform.python_version()}
    for package in ("foxglove-sdk", "eclipse-zenoh", "numpy", "scipy", "scikit-learn", "pydantic"):
        try:
            out[package] = package_metadata.version(package)
        except package_metadata.PackageNotFoundError:
            out[package] = "not installed"
    return out


def _plain(value: Any) -> Any:
    """A config dataclass as JSON-ready data (paths as strings)."""
    return json.loads(json.dumps(dataclasses.asdict(value), default=str))


def run_metadata(goal: Goal, ctx: GoalContext, controller: GoalController,
                 workspace: Workspace | None) -> dict[str, dict[str, Any]]:
    """The metadata records of a run: the goal, the versions, the service's configuration (without its
    Zenoh section, which may hold credentials), the goal's controller and the endpoint."""
    service = _plain(ctx.config)
    service.pop("zenoh", None)
    info = ctx.endpoint.info
    return {
        "goal": {"goal_id": goal.goal_id, "client_id": goal.client_id,
                 "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "goal": goal.to_dict()},
        "versions": versions(),
        "service": {"prefix": ctx.config.prefix, "config": service},
        "controller": {"seed": str(controller.seed), "config": _plain(controller.config)},
        "endpoint": {"info": info.to_dict() if info is not None else None,
                     "workspace": workspace.to_dict() if workspace is not None else None},
    }


def model_provenance(source: Any, name: str | None, models: Any) -> dict[str, Any]:
    """The ``model`` metadata: where the goal's models came from (learned, stored or analytic) and their
    own metadata (object, creation, pushes, source goal, ...)."""
    return {"source": getattr(source, "source", ""), "name": name or "",
            "metadata": getattr(models, "metadata", {}) or {}}
