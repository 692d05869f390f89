"""Layering JSON onto typed, frozen config dataclasses (the one loader of every ``*Config``).

``merge(defaults, data)`` returns a copy of ``defaults`` with the keys of ``data`` (a parsed JSON
object, nested for nested dataclasses) replaced after a check against the field's current type:
numbers for floats (ints are widened), ints, bools, strings, ``Path`` from a string, tuples from a
list (a tuple of floats keeps its length). Errors name the dotted field: ``loop.rate_hz: expected
a number, got 'fast'``. Range checks stay with each config (``validate`` / ``load_config``).
"""

from __future__ import annotations

import json
from dataclasses import fields, is_dataclass, replace
from pathlib import Path
from typing import Any, TypeVar

from unopush.errors import ConfigError

T = TypeVar("T")


def read_json(path: str | Path) -> Any:
    """The parsed JSON of a config file; unreadable or malformed files raise ``ConfigError``."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot read config {path}: {exc}") from exc


def merge(defaults: T, data: Any, where: str = "") -> T:
    """``defaults`` with the options in ``data`` applied (see the module doc)."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where.rstrip('.') or 'config'}: must be an object")
    known = {f.name for f in fields(defaults)}
    changes: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{where}{key}"
        if key not in known:
            raise ConfigError(f"{name}: unknown option")
        changes[key] = _value(getattr(defaults, key), value, name)
    return replace(defaults, **changes)


def _value(current: Any, value: Any, name: str) -> Any:
    if is_dataclass(current):
        return merge(current, value, f"{name}.")
    if isinstance(current, bool) or isinstance(value, bool):
        if not (isinstance(current, bool) and isinstance(value, bool)):
            raise ConfigError(f"{name}: expected {type(current).__name__}, got {value!r}")
        return value
    if isinstance(current, float):
        if not isinstance(value, int | float):
            raise ConfigError(f"{name}: expected a number, got {value!r}")
        return float(value)
    if isinstance(current, int):
        if not isinstance(value, int):
            raise ConfigError(f"{name}: expected an integer, got {value!r}")
        return value
    if isinstance(current, str | Path):
        if not isinstance(value, str):
            raise ConfigError(f"{name}: expected a string, got {value!r}")
        return type(current)(value) if isinstance(current, Path) else value
    if isinstance(current, tuple):
        if not isinstance(value, list):
            raise ConfigError(f"{name}: expected a list, got {value!r}")
        if current and all(isinstance(v, float) for v in current):
            if len(value) != len(current) or not all(isinstance(v, int | float) and not isinstance(v, bool)
                                                      for v in value):
                raise ConfigError(f"{name}: expected a list of {len(current)} numbers, got {value!r}")
            return tuple(float(v) for v in value)
        return tuple(value)
    return value
