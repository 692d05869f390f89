"""The systemd units of deploy/systemd: they parse (systemd-analyze verify when it is installed, and
always a strict structural check), each runs as its own user with its own environment file, Zenoh
login and basic hardening, and each ExecStart command line is accepted by its program."""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess

import pytest
from unopush import cli
from unopush.bench.perception import BINARY as PERCEPTION_BINARY
from unopush.client.options import zenoh_config
from unopush.transport.session import router_config, with_environment_credentials

from tests.support.deploy import (
    DEPLOY,
    INSTALLED,
    UNITS,
    UnitSyntaxError,
    exec_argv,
    local_path,
    parse_unit,
    router_usernames,
    router_users,
    unit_env,
    values,
)
from tests.support.processes import BIN, REPO

CELL = {"router", "sim", "franka", "camera", "perception", "service"}
HARDENING = {"NoNewPrivileges": "yes", "ProtectSystem": "strict", "ProtectHome": "yes", "PrivateTmp": "yes",
             "Restart": "on-failure"}
UNOPUSH = "/opt/unopush/.venv/bin/unopush"
SIDECAR = "/opt/unopush/build/perception_cpp/uno-perception"


def name(unit_path) -> str:
    return unit_path.stem.removeprefix("unopush-")


def test_there_is_one_unit_per_process_of_a_cell():
    assert {name(p) for p in UNITS} == CELL


@pytest.mark.parametrize("unit_path", UNITS, ids=name)
def test_each_unit_is_hardened_and_has_its_own_user_and_environment_file(unit_path):
    unit = parse_unit(unit_path)
    for key, value in HARDENING.items():
        assert values(unit, "Service", key) == [value], key
    assert values(unit, "Service", "User") == [f"unopush-{name(unit_path)}"]
    assert values(unit, "Service", "EnvironmentFile") == [f"{INSTALLED}env/{name(unit_path)}.env"]
    assert local_path(values(unit, "Service", "EnvironmentFile")[0]).is_file()
    assert values(unit, "Unit", "Description") and values(unit, "Install", "WantedBy") == ["multi-user.target"]
    assert f"unopush-{name(unit_path)} " in (DEPLOY / "sysusers-unopush.conf").read_text()


@pytest.mark.parametrize("unit_path", UNITS, ids=name)
def test_each_client_unit_logs_in_as_a_router_user_of_its_own(unit_path):
    env = unit_env(parse_unit(unit_path))
    if name(unit_path) == "router":
        assert "UNOPUSH_ZENOH_USER" not in env  # it checks the others' credentials, it has none
        return
    user = env["UNOPUSH_ZENOH_USER"]
    assert user == name(unit_path) and user in router_usernames()
    assert router_users()[user] == env["UNOPUSH_ZENOH_PASSWORD"]


def test_the_structural_check_refuses_a_broken_unit(tmp_path):
    broken = tmp_path / "broken.service"
    for text in ("[Service]\nExecStart /bin/true\n", "User=x\n[Service]\n", "[Service]\nA=1\n[Service]\nB=2\n"):
        broken.write_text(text)
        with pytest.raises(UnitSyntaxError):
            parse_unit(broken)


def test_systemd_accepts_the_units(tmp_path):
    if shutil.which("systemd-analyze") is None:
        pytest.skip("systemd-analyze not installed (the structural checks above still ran)")
    # systemd-analyze also checks that ExecStart's program exists: point it at this tree's
    programs = {UNOPUSH: str(BIN / "unopush"), SIDECAR: str(PERCEPTION_BINARY)}
    copies = []
    for unit_path in UNITS:
        text = unit_path.read_text()
        for installed, here in programs.items():
            text = text.replace(installed, here)
        if str(PERCEPTION_BINARY) in text and not PERCEPTION_BINARY.exists():
            continue  # not built here (make cpp): the structural checks cover it
        (tmp_path / unit_path.name).write_text(text)
        copies.append(unit_path.name)
    run = subprocess.run(["systemd-analyze", "verify", *copies], cwd=tmp_path, capture_output=True, text=True,
                         timeout=60)
    # systemd-analyze only warns (exit 0) about an unknown key or a line without '=': refuse any output
    assert run.returncode == 0 and not run.stderr.strip() and not run.stdout.strip(), run.stderr + run.stdout


class _Parsed(BaseException):
    """Raised by the patched parse_args so that a command stops right after parsing its command line."""

    def __init__(self, namespace: argparse.Namespace):
        super().__init__()
        self.namespace = namespace


def parsed_command_line(argv: list[str], monkeypatch) -> argparse.Namespace:
    """The namespace `unopush argv...` parses its options into (a usage error fails the test)."""
    original = argparse.ArgumentParser.parse_args

    def parse_and_stop(self, args=None, namespace=None):
        raise _Parsed(original(self, args, namespace))

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse_and_stop)
    with pytest.raises(_Parsed) as stop:
        cli.main(argv)
    return stop.value.namespace


def local_argv(unit_path) -> tuple[list[str], dict[str, str]]:
    """ExecStart with the installed config files replaced by their deploy/ examples, and its environment."""
    unit = parse_unit(unit_path)
    env = unit_env(unit)
    argv = [str(local_path(word)) if word.startswith(INSTALLED) else word for word in exec_argv(unit, env)]
    for word in argv[1:]:
        assert not word.startswith(str(DEPLOY)) or os.path.exists(word), f"{word}: no such example file in deploy/"
    return argv, env


@pytest.mark.parametrize("unit_path", UNITS, ids=name)
def test_each_command_line_is_accepted_by_its_program(unit_path, monkeypatch):
    argv, env = local_argv(unit_path)
    if argv[0] == SIDECAR:
        if not PERCEPTION_BINARY.exists():
            pytest.skip("uno-perception not built (make cpp)")
        clean = {k: v for k, v in os.environ.items() if not k.startswith(("UNOPUSH_", "ZENOH_"))}
        run = subprocess.run([str(PERCEPTION_BINARY), *argv[1:], "--check-config"], env={**clean, **env},
                             capture_output=True, text=True, timeout=60, cwd=REPO)
        assert run.returncode == 0, run.stderr
        assert f"user {env['UNOPUSH_ZENOH_USER']}" in run.stdout and "zenoh-client.json5" in run.stdout, run.stdout
        return
    assert argv[0] == UNOPUSH
    if argv[1] not in cli.COMMANDS:
        pytest.skip(f"`unopush {argv[1]}` is not in this tree (the camera endpoint is written separately)")
    for key in [k for k in os.environ if k.startswith(("UNOPUSH_", "ZENOH_"))]:
        monkeypatch.delenv(key)
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    args = parsed_command_line(argv[1:], monkeypatch)
    if argv[1] == "router":
        router_config(args.listen, args.config)  # Zenoh reads the router file
        return
    zenoh = with_environment_credentials(zenoh_config(args))
    assert zenoh.config_file and zenoh.config_file.endswith("zenoh-client.json5")
    assert zenoh.user == env["UNOPUSH_ZENOH_USER"] and zenoh.password == env["UNOPUSH_ZENOH_PASSWORD"]
    zenoh.to_zenoh()  # Zenoh reads the client file with the credentials on top
