"""Where things live outside the source tree: the user's data and config folders, and user-given paths.

Every path a user types is resolved against the caller's working directory before it is handed to a
child process (children may run elsewhere); defaults go to the XDG user folders, never into a checkout."""

from __future__ import annotations

import os
from pathlib import Path

APP = "unopush"


def _xdg(variable: str, fallback: str) -> Path:
    value = os.environ.get(variable, "")
    # the XDG spec: a relative value is invalid and must be ignored
    base = Path(value) if value and Path(value).is_absolute() else Path.home() / fallback
    return base / APP


def user_data_dir() -> Path:
    """``$XDG_DATA_HOME/unopush`` or ``~/.local/share/unopush``: the model store and run records."""
    return _xdg("XDG_DATA_HOME", ".local/share")


def user_config_dir() -> Path:
    """``$XDG_CONFIG_HOME/unopush`` or ``~/.config/unopush``: the user's tag map."""
    return _xdg("XDG_CONFIG_HOME", ".config")


def default_store_dir() -> Path:
    return user_data_dir() / "models"


def default_runs_dir() -> Path:
    return user_data_dir() / "runs"


def user_path(path: str | os.PathLike[str]) -> Path:
    """A user-given path made absolute against the caller's working directory (``~`` expanded)."""
    return Path(path).expanduser().absolute()
