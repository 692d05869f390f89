"""UNO Push: GP-model + sampling-MPC object pushing over Zenoh (docs/client.md for the Python API).

``unopush.Client`` / ``unopush.AsyncClient`` and the typed references (``Circle``, ``Square``,
``Letter``, ``Waypoints``) are imported on first use, so ``import unopush`` stays cheap (no Zenoh,
no pydantic) for the command line and for tools that only read the version.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from unopush.blas_kernels import pin_blas_kernels

pin_blas_kernels()  # before anything loads numpy: the same digits on every machine (unopush/blas_kernels.py)

__version__ = "0.1.0"

# public name -> the module that defines it (imported by __getattr__ on first use)
_LAZY = {
    "Client": "unopush.client.api",
    "UnoPushClient": "unopush.client.api",
    "AsyncClient": "unopush.client.async_api",
    "AsyncGoalHandle": "unopush.client.async_api",
    "GoalHandle": "unopush.client.goal_handle",
    "Circle": "unopush.client.references",
    "Square": "unopush.client.references",
    "Letter": "unopush.client.references",
    "Waypoints": "unopush.client.references",
}
__all__ = ["AsyncClient", "AsyncGoalHandle", "Circle", "Client", "GoalHandle", "Letter", "Square", "UnoPushClient",
           "Waypoints", "__version__"]

if TYPE_CHECKING:
    from unopush.client.api import Client, UnoPushClient
    from unopush.client.async_api import AsyncClient, AsyncGoalHandle
    from unopush.client.goal_handle import GoalHandle
    from unopush.client.references import Circle, Letter, Square, Waypoints


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'unopush' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
