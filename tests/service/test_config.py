"""The service's typed configuration: defaults, file and overrides, and clear errors."""

import json

import pytest
from unopush.errors import ConfigError
from unopush.service.config import load_config


def test_defaults_file_and_overrides(tmp_path):
    assert load_config().loop.rollout_precision == "float32"
    path = tmp_path / "service.json"
    path.write_text(json.dumps({"loop": {"rate_hz": 10, "rollout_precision": "float64"}}))
    cfg = load_config(path, {"loop": {"rate_hz": 25.0}})
    assert cfg.loop.rollout_precision == "float64" and cfg.loop.rate_hz == 25.0
    assert isinstance(load_config(path).loop.rate_hz, float)


@pytest.mark.parametrize("data, message", [
    ({"loop": {"rollout_precision": "float16"}}, "loop.rollout_precision"),
    ({"loop": {"rate_hz": "fast"}}, "loop.rate_hz"),
    ({"loop": {"no_such_option": 1}}, "loop.no_such_option: unknown option"),
    ({"loop": 3}, "loop: must be an object"),
])
def test_bad_options_name_the_field(tmp_path, data, message):
    path = tmp_path / "service.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match=message):
        load_config(path)
