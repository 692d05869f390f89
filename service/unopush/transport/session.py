"""Opening Zenoh sessions the way every UNO Push process does.

Clients connect to one router with multicast scouting off (deterministic, works in sandboxes) and a
short link lease so a frozen peer is noticed within about a second. Zenoh errors are translated into
:class:`~unopush.errors.TransportError` here, at the boundary.
"""

from __future__ import annotations

import json
import os
import socket
from dataclasses import dataclass, replace

import zenoh

from unopush.errors import TransportError

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
LINK_LEASE_MS = 1000  # a frozen peer is seen as gone after ~0.75 s (measured on this machine)


@dataclass(frozen=True)
class ZenohConfig:
    """Where and how to reach Zenoh. ``connect`` is a Zenoh endpoint such as ``tcp/127.0.0.1:7447``."""

    connect: str = DEFAULT_ENDPOINT
    mode: str = "client"
    link_lease_ms: int = LINK_LEASE_MS
    user: str | None = None
    password: str | None = None

    def to_zenoh(self) -> zenoh.Config:
        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps(self.mode))
        conf.insert_json5("connect/endpoints", json.dumps([self.connect]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("transport/link/tx/lease", str(self.link_lease_ms))
        if self.user is not None:
            conf.insert_json5("transport/auth/usrpwd/user", json.dumps(self.user))
            conf.insert_json5("transport/auth/usrpwd/password", json.dumps(self.password or ""))
        return conf


def open_session(config: ZenohConfig) -> zenoh.Session:
    """Open a client session; raise TransportError if the router cannot be reached.

    Credentials come from the config or, for processes started by systemd units, from the
    environment variables UNOPUSH_ZENOH_USER / UNOPUSH_ZENOH_PASSWORD."""
    if config.user is None and os.environ.get("UNOPUSH_ZENOH_USER"):
        config = replace(config, user=os.environ["UNOPUSH_ZENOH_USER"],
                         password=os.environ.get("UNOPUSH_ZENOH_PASSWORD", ""))
    try:
        return zenoh.open(config.to_zenoh())
    except Exception as exc:  # zenoh raises ZError, a plain Exception subclass
        raise TransportError(f"cannot open a Zenoh session to {config.connect}: {exc}") from exc


def router_config(listen: str, config_file: str | None = None) -> zenoh.Config:
    """A router-mode config listening on ``listen`` (loopback by default), scouting off."""
    try:
        conf = zenoh.Config.from_file(config_file) if config_file else zenoh.Config()
        conf.insert_json5("mode", '"router"')
        conf.insert_json5("listen/endpoints", json.dumps([listen]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("transport/link/tx/lease", str(LINK_LEASE_MS))
    except Exception as exc:
        raise TransportError(f"invalid router configuration: {exc}") from exc
    return conf


def open_router(listen: str, config_file: str | None = None) -> zenoh.Session:
    try:
        return zenoh.open(router_config(listen, config_file))
    except Exception as exc:
        raise TransportError(f"cannot start a Zenoh router on {listen}: {exc}") from exc


def free_tcp_port(host: str = "127.0.0.1") -> int:
    """A TCP port that was free a moment ago (for tests and ad-hoc routers)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]
