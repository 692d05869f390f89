"""Layering JSON onto typed, frozen config dataclasses (the one loader of every ``*Config``).

``merge(defaults, data)`` returns a copy of ``defaults`` with the keys of ``data`` (a parsed JSON
object, nested for nested dataclasses) replaced after a check against the field's annotated type
(the type of its current value when the annotation cannot be resolved): numbers for floats (ints
are widened), ints, bools, strings, one of the values of a ``Literal``, ``Path`` from a string,
tuples from a list (element by element: ``tuple[float, float]`` takes a list of exactly 2
numbers, ``tuple[str, ...]`` a list of strings; nested, e.g. a workspace
``((xmin, xmax), (ymin, ymax))``), and ``null`` for ``X | None`` fields. Errors name the dotted
field: ``loop.rate_hz: expected a number, got 'fast'``. Range checks stay with each config
(``validate`` / ``load_config``).
"""

from __future__ import annotations

import json
import types
import typing
from dataclasses import fields, is_dataclass, replace
from pathlib import Path
from typing import Any, Literal, TypeVar, Union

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
    hints = _hints(type(defaults))
    changes: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{where}{key}"
        if key not in known:
            raise ConfigError(f"{name}: unknown option")
        current = getattr(defaults, key)
        if is_dataclass(current):
            changes[key] = merge(current, value, f"{name}.")
        else:
            changes[key] = _value(hints.get(key, _hint_of(current)), value, name)
    return replace(defaults, **changes)


def _hints(cls: type) -> dict[str, Any]:
    """The resolved field annotations of ``cls``; empty when they cannot be resolved (the current
    values' types are used then)."""
    try:
        return typing.get_type_hints(cls)
    except Exception:  # a forward reference only a type checker sees: fall back, do not fail the load
        return {}


def _hint_of(current: Any) -> Any:
    """A type for a field known only by its current value (the loader's rules before annotations)."""
    if isinstance(current, tuple):
        if current and all(isinstance(v, float) for v in current):
            return tuple[(float,) * len(current)]
        return tuple[Any, ...]
    return Any if current is None else type(current)


def _value(hint: Any, value: Any, name: str) -> Any:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        options = [a for a in args if a is not type(None)]
        if len(options) != 1:
            return value  # a union the loader does not choose between: taken as it is
        return _value(options[0], value, name)
    if origin is Literal:
        if not any(value == a and type(value) is type(a) for a in args):
            raise ConfigError(f"{name}: expected one of {', '.join(map(repr, args))}, got {value!r}")
        return value
    if origin is tuple:
        return _tuple(args, value, name)
    if is_dataclass(hint) and isinstance(hint, type):
        return merge(hint(), value, f"{name}.")
    return _scalar(hint, value, name)


def _scalar(hint: Any, value: Any, name: str) -> Any:
    if hint not in (bool, float, int, str, Path):
        return value  # Any, or a type the loader does not know: taken as it is
    if hint is bool or isinstance(value, bool):
        if not (hint is bool and isinstance(value, bool)):
            raise ConfigError(f"{name}: expected {hint.__name__}, got {value!r}")
        return value
    if hint is float:
        if not isinstance(value, int | float):
            raise ConfigError(f"{name}: expected a number, got {value!r}")
        return float(value)
    if hint is int:
        if not isinstance(value, int):
            raise ConfigError(f"{name}: expected an integer, got {value!r}")
        return value
    if not isinstance(value, str):
        raise ConfigError(f"{name}: expected a string, got {value!r}")
    return Path(value) if hint is Path else value


def _tuple(args: tuple[Any, ...], value: Any, name: str) -> tuple:
    if not isinstance(value, list):
        raise ConfigError(f"{name}: expected a list, got {value!r}")
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_value(args[0], v, f"{name}[{i}]") for i, v in enumerate(value))
    if len(value) != len(args):
        what = f"{len(args)} numbers" if all(a is float for a in args) else f"{len(args)} items"
        raise ConfigError(f"{name}: expected a list of {what}, got {value!r}")
    return tuple(_value(a, v, f"{name}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
