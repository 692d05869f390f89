"""The shared options: command line > environment > config file > default, for clients and for `serve`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from unopush.client.common import parser
from unopush.client.options import component_config, prefix_of, zenoh_config
from unopush.service.config import load_config
from unopush.service.main import overrides, parse_args

REPO = Path(__file__).resolve().parents[2]
ENV = {"UNOPUSH_CONNECT": "tcp/10.0.0.1:7447,tcp/10.0.0.2:7447", "UNOPUSH_PREFIX": "uno/env",
       "ZENOH_CONFIG": "/etc/zenoh/env.json5"}


def parse(*argv: str):
    return parser("unopush test", None).parse_args(list(argv))


def test_defaults_without_environment():
    args = parse()
    config = zenoh_config(args, environ={})
    assert config.endpoints == ("tcp/127.0.0.1:7447",) and config.mode is None and config.config_file is None
    assert prefix_of(args, environ={}) == "uno/panda"


def test_the_environment_fills_what_the_command_line_leaves_unset():
    args = parse()
    config = zenoh_config(args, environ=ENV)
    assert config.endpoints == ("tcp/10.0.0.1:7447", "tcp/10.0.0.2:7447")
    assert config.config_file == "/etc/zenoh/env.json5"
    assert prefix_of(args, environ=ENV) == "uno/env"


def test_the_command_line_wins_over_the_environment():
    args = parse("-e", "tcp/1.2.3.4:7447", "--connect", "tcp/5.6.7.8:7447,tcp/9.9.9.9:7447", "-c", "mine.json5",
                 "--prefix", "uno/cli", "-m", "peer", "-l", "tcp/0.0.0.0:7448", "--cfg", "a/b:1", "--cfg", "c:\"x:y\"")
    config = zenoh_config(args, environ=ENV)
    assert config.endpoints == ("tcp/1.2.3.4:7447", "tcp/5.6.7.8:7447", "tcp/9.9.9.9:7447")
    assert (config.config_file, config.mode, config.listen) == ("mine.json5", "peer", ("tcp/0.0.0.0:7448",))
    assert config.cfg == ("a/b:1", 'c:"x:y"')
    assert prefix_of(args, environ=ENV) == "uno/cli"


def test_a_cfg_without_a_colon_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        parse("--cfg", "mode")
    assert exc.value.code == 2 and "KEY:VALUE" in capsys.readouterr().err


def test_serve_takes_environment_over_its_config_file_and_the_command_line_over_both():
    service_json = str(REPO / "deploy" / "service.json")
    from_file = load_config(parse_args(["--service-config", service_json]).service_config, overrides(
        parse_args([]), environ={}))
    assert from_file.zenoh.endpoints == ("tcp/127.0.0.1:7447",) and from_file.zenoh.user == "service"
    args = parse_args(["--service-config", service_json])
    env = load_config(args.service_config, overrides(args, environ=ENV))
    assert env.zenoh.endpoints == ("tcp/10.0.0.1:7447", "tcp/10.0.0.2:7447") and env.prefix == "uno/env"
    assert env.zenoh.user == "service"  # what the environment does not set stays the file's
    args = parse_args(["--service-config", service_json, "-e", "tcp/1.1.1.1:7447", "--prefix", "uno/cli"])
    cli = load_config(args.service_config, overrides(args, environ=ENV))
    assert cli.zenoh.endpoints == ("tcp/1.1.1.1:7447",) and cli.prefix == "uno/cli"


def test_serve_still_reads_an_older_config_flag_naming_its_own_file(capsys):
    """The deployed unit runs `unopush serve --config /etc/unopush/service.json`."""
    args = parse_args(["--config", str(REPO / "deploy" / "service.json")])
    assert args.service_config.endswith("service.json") and args.zenoh_config is None
    assert "--service-config" in capsys.readouterr().err


def test_a_zenoh_config_file_stays_one(tmp_path):
    zenoh_file = tmp_path / "zenoh.json"
    zenoh_file.write_text(json.dumps({"mode": "client", "connect": {"endpoints": ["tcp/127.0.0.1:7447"]}}))
    assert component_config(str(zenoh_file), None, {"zenoh", "prefix", "loop"}, "--service-config") == (
        str(zenoh_file), None)
    assert component_config(str(REPO / "deploy" / "router.json5"), None, {"mode"}, "--x") == (
        str(REPO / "deploy" / "router.json5"), None)


def test_the_zenoh_config_file_has_its_long_name_and_keeps_the_older_one():
    zenoh_file = str(REPO / "deploy" / "zenoh-client.json5")
    for flag in ("-c", "--zenoh-config", "--config"):
        assert zenoh_config(parse(flag, zenoh_file), environ={}).config_file == zenoh_file
