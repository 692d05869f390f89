"""The shipped deploy/ files as tests read them: systemd units, their environment files, the router
users, and the shipped router / client Zenoh configs patched for a test (a free loopback port, a
temporary users file) and nothing else."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

from tests.support.processes import REPO

DEPLOY = REPO / "deploy"
UNITS = sorted((DEPLOY / "systemd").glob("*.service"))
INSTALLED = "/etc/unopush/"  # where docs/hardware.md installs the files of deploy/

_SECTION = re.compile(r"^\[(?P<name>[A-Za-z]+)\]$")
_ASSIGNMENT = re.compile(r"^(?P<key>[A-Za-z][A-Za-z0-9]*)=(?P<value>.*)$")


class UnitSyntaxError(ValueError):
    pass


def parse_unit(path: Path) -> dict[str, list[tuple[str, str]]]:
    """Sections -> (key, value) lines of a unit file; raises UnitSyntaxError for a line that is none of
    a comment, a blank, a ``[Section]`` or a ``Key=value`` inside a section (no continuation lines)."""
    sections: dict[str, list[tuple[str, str]]] = {}
    current: list[tuple[str, str]] | None = None
    for number, raw in enumerate(path.read_text().splitlines(), 1):
        line = raw.strip()
        if not line or line[0] in "#;":
            continue
        if raw.rstrip().endswith("\\"):
            raise UnitSyntaxError(f"{path.name}:{number}: continuation lines are not used in these units")
        if m := _SECTION.match(line):
            if m["name"] in sections:
                raise UnitSyntaxError(f"{path.name}:{number}: section [{m['name']}] twice")
            current = sections.setdefault(m["name"], [])
        elif (m := _ASSIGNMENT.match(line)) and current is not None:
            current.append((m["key"], m["value"].strip()))
        else:
            raise UnitSyntaxError(f"{path.name}:{number}: not a Key=value line in a section: {raw!r}")
    return sections


def values(unit: dict[str, list[tuple[str, str]]], section: str, key: str) -> list[str]:
    return [v for k, v in unit.get(section, []) if k == key]


def read_env(path: Path) -> dict[str, str]:
    """An EnvironmentFile's ``KEY=value`` lines (comments and blanks skipped; values unquoted)."""
    env = {}
    for line in path.read_text().splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            key, sep, value = line.partition("=")
            assert sep and re.fullmatch(r"[A-Z_][A-Z0-9_]*", key), f"{path.name}: bad line {line!r}"
            env[key] = value.strip().strip('"')
    return env


def local_path(installed: str) -> Path:
    """The deploy/ file an installed path (``/etc/unopush/...``) is a copy of."""
    assert installed.startswith(INSTALLED), installed
    return DEPLOY / installed[len(INSTALLED):]


def unit_env(unit: dict[str, list[tuple[str, str]]]) -> dict[str, str]:
    """The environment a unit runs with: its EnvironmentFile (the deploy/env example) and Environment=."""
    env: dict[str, str] = {}
    for path in values(unit, "Service", "EnvironmentFile"):
        env.update(read_env(local_path(path.lstrip("-"))))
    for item in values(unit, "Service", "Environment"):
        key, _, value = item.partition("=")
        env[key] = value
    return env


def exec_argv(unit: dict[str, list[tuple[str, str]]], env: dict[str, str]) -> list[str]:
    """ExecStart as systemd runs it: ``${VAR}`` replaced from the environment (unset: an error here,
    an empty argument for systemd), split into words."""
    (line,) = values(unit, "Service", "ExecStart")

    def substitute(m: re.Match[str]) -> str:
        assert m[1] in env, f"ExecStart uses ${{{m[1]}}}, which its environment file does not set"
        return env[m[1]]

    return shlex.split(re.sub(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}", substitute, line))


def router_users(path: Path = DEPLOY / "router-users.example") -> dict[str, str]:
    return dict(line.split(":", 1) for line in path.read_text().split())


def router_usernames(path: Path = DEPLOY / "router.json5") -> set[str]:
    """Every username the router's ACL subjects name."""
    return {name for group in re.findall(r"usernames:\s*\[([^\]]*)\]", path.read_text())
            for name in re.findall(r'"([^"]+)"', group)}


def secured_router_config(tmp: Path, users: dict[str, str]) -> Path:
    """deploy/router.json5 with its users file replaced by one holding ``users``."""
    users_file = tmp / "router-users.txt"
    users_file.write_text("".join(f"{u}:{p}\n" for u, p in users.items()))
    text, n = re.subn(r'dictionary_file: "[^"]+"', f'dictionary_file: "{users_file}"',
                      (DEPLOY / "router.json5").read_text())
    assert n == 1, "deploy/router.json5 no longer names one dictionary_file"
    config = tmp / "router.json5"
    config.write_text(text)
    return config


def client_config(tmp: Path, endpoint: str) -> Path:
    """deploy/zenoh-client.json5 connecting to ``endpoint`` instead of the shipped router address."""
    text, n = re.subn(r'connect: \{ endpoints: \["[^"]+"\] \}', f'connect: {{ endpoints: ["{endpoint}"] }}',
                      (DEPLOY / "zenoh-client.json5").read_text())
    assert n == 1, "deploy/zenoh-client.json5 no longer names one connect endpoint"
    config = tmp / "zenoh-client.json5"
    config.write_text(text)
    return config
