"""unopush.typed_config: the one JSON → config-dataclass loader (pure logic)."""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import pytest
from unopush.errors import ConfigError
from unopush.typed_config import merge, read_json


@dataclass(frozen=True)
class Inner:
    x: tuple[float, float] = (0.0, 1.0)


@dataclass(frozen=True)
class Outer:
    rate_hz: float = 20.0
    count: int = 3
    enabled: bool = True
    name: str = "a"
    where: Path = Path("runs")
    names: tuple[str, ...] = ("p", "q")
    inner: Inner = field(default_factory=Inner)
    box: tuple[tuple[float, float], tuple[float, float]] | None = None
    epsilon: float | None = 0.15
    mode: Literal["fast", "exact"] = "fast"


def test_layers_keep_unset_fields_and_convert():
    a = merge(Outer(), {"rate_hz": 10, "inner": {"x": [1, 2]}, "where": "/tmp/r", "names": ["z"]})
    assert a == Outer(rate_hz=10.0, where=Path("/tmp/r"), names=("z",), inner=Inner((1.0, 2.0)))
    assert isinstance(a.rate_hz, float)
    b = merge(a, {"count": 5, "inner": {}})  # a second layer changes only what it names
    assert b.count == 5 and b.rate_hz == 10.0 and b.inner.x == (1.0, 2.0)


@pytest.mark.parametrize("data, message", [
    ({"nope": 1}, "nope: unknown option"),
    ({"inner": {"y": 1}}, "inner.y: unknown option"),
    ({"rate_hz": "fast"}, "rate_hz: expected a number"),
    ({"rate_hz": True}, "rate_hz: expected float"),
    ({"count": 2.5}, "count: expected an integer"),
    ({"enabled": 1}, "enabled: expected bool"),
    ({"name": 3}, "name: expected a string"),
    ({"inner": {"x": [1, 2, 3]}}, "inner.x: expected a list of 2 numbers"),
    ({"inner": 7}, "inner: must be an object"),
    ({"names": "p"}, "names: expected a list"),
    ({"names": ["p", 3]}, r"names\[1\]: expected a string"),
    ({"box": [[0, 1]]}, "box: expected a list of 2 items"),
    ({"box": [[0, 1], [0, "2"]]}, r"box\[1\]\[1\]: expected a number"),
    ({"epsilon": "small"}, "epsilon: expected a number"),
    ({"count": None}, "count: expected an integer"),
    ({"mode": "slow"}, "mode: expected one of 'fast', 'exact', got 'slow'"),
])
def test_bad_values_name_the_field(data, message):
    with pytest.raises(ConfigError, match=message):
        merge(Outer(), data)


def test_optional_nested_tuple_and_literal_fields():
    a = merge(Outer(), {"box": [[-0.2, 0.2], [0, 1]], "epsilon": None, "mode": "exact"})
    assert a.box == ((-0.2, 0.2), (0.0, 1.0)) and isinstance(a.box[1][0], float)
    assert a.epsilon is None and a.mode == "exact"
    b = merge(a, {"box": None, "epsilon": 1})  # back to unset, and a number again
    assert b.box is None and b.epsilon == 1.0 and isinstance(b.epsilon, float)


def test_read_json_errors(tmp_path):
    with pytest.raises(ConfigError, match="cannot read config"):
        read_json(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ConfigError, match="cannot read config"):
        read_json(bad)
    with pytest.raises(ConfigError, match="config: must be an object"):
        merge(Outer(), [1, 2])
