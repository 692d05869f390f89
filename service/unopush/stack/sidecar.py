"""Finding the C++ perception sidecar (``uno-perception``) without assuming a source checkout.

Search order: an explicit path (``--perception-binary`` or ``$UNOPUSH_PERCEPTION_BIN``), then
``uno-perception`` on ``PATH``, then ``build/perception_cpp/uno-perception`` of the source checkout
this package runs from (an editable install)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from unopush.errors import ConfigError
from unopush.paths import user_path

BINARY_NAME = "uno-perception"
ENV_BINARY = "UNOPUSH_PERCEPTION_BIN"
SOURCE_CHECKOUT = Path(__file__).resolve().parents[3]  # service/unopush/stack -> the repository, if any


def checkout_binary() -> Path | None:
    """The sidecar built by ``make cpp`` in the source checkout, when this package runs from one."""
    if not (SOURCE_CHECKOUT / "perception_cpp").is_dir():
        return None
    candidate = SOURCE_CHECKOUT / "build" / "perception_cpp" / BINARY_NAME
    return candidate if os.access(candidate, os.X_OK) else None


def find_perception_binary(explicit: str | os.PathLike[str] | None = None) -> Path | None:
    """The sidecar to run, or None when there is none. An explicit path that is not an executable
    is an error (ConfigError), not a reason to look elsewhere."""
    chosen = explicit if explicit is not None else os.environ.get(ENV_BINARY) or None
    if chosen is not None:
        path = user_path(chosen)
        if not (path.is_file() and os.access(path, os.X_OK)):
            source = "--perception-binary" if explicit is not None else f"${ENV_BINARY}"
            raise ConfigError(f"{source}: {path} is not an executable file")
        return path
    on_path = shutil.which(BINARY_NAME)
    return Path(on_path) if on_path else checkout_binary()


def missing_binary_message() -> str:
    return (f"perception sidecar {BINARY_NAME!r} not found: give --perception-binary PATH, put it on PATH "
            f"or build it in a source checkout with `make cpp`")
