"""Opening Zenoh sessions the way every UNO Push process does: the one place a Zenoh config is built.

Without a Zenoh config file, a session is a client of one router (``tcp/127.0.0.1:7447``) with
multicast scouting off (deterministic, works in sandboxes) and a 3 s link lease so a frozen peer is
noticed within about three seconds (2.75 s measured). A config file (``-c/--zenoh-config``, older name ``--config``, or
``ZENOH_CONFIG``) replaces these defaults, as it does for zenohd; the explicit options (endpoints, mode,
``--cfg KEY:VALUE``) and the credentials of the environment always go on top of it. How the command
line and the environment fill a :class:`ZenohConfig` is in ``unopush.client.options``.

Zenoh's errors carry Rust source paths and debug dumps; they are translated here, at the boundary,
into :class:`~unopush.errors.ConfigError` (a setting Zenoh refuses) and
:class:`~unopush.errors.TransportError` (nothing to connect to) with short messages.
"""

from __future__ import annotations

import json
import os
import re
import socket
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace

import zenoh

from unopush.errors import ConfigError, TransportError

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
# a frozen peer is seen as gone after ~2.75 s (measured). With 1 s (~0.75 s) clients lost live peers on a
# loaded 2-core CI machine, most likely a process stalling past the lease (docs/reliability.md, row 14).
# The robot does not wait for the lease: the endpoints stop a motion 0.5 s after the last command and the
# service 0.3 s after the last pose
LINK_LEASE_MS = 3000
MODES = ("peer", "client", "router")
DEFAULT_MODE = "client"
ENV_USER = "UNOPUSH_ZENOH_USER"          # router credentials of a process (a systemd unit's environment file)
ENV_PASSWORD = "UNOPUSH_ZENOH_PASSWORD"
ENV_ZENOH_LOG = "UNOPUSH_ZENOH_LOG"      # a RUST_LOG-style filter: Zenoh's own log on stdout (diagnosis)

Endpoints = tuple[str, ...]


@dataclass(frozen=True)
class ZenohConfig:
    """Where and how to reach Zenoh; ``None`` / ``()`` mean "not set" (the defaults or the config file apply).

    ``connect`` takes one endpoint such as ``tcp/127.0.0.1:7447``, a comma-separated list or a
    tuple; it is kept as a tuple. ``cfg`` holds zenohd-style ``KEY:VALUE`` inserts (JSON5 values),
    applied last, in order.
    """

    connect: str | Endpoints | None = None
    listen: Endpoints = ()
    mode: str | None = None
    config_file: str | None = None
    cfg: tuple[str, ...] = ()
    link_lease_ms: int | None = None
    user: str | None = None
    password: str | None = None
    # Zenoh's shared memory (None: Zenoh's default, on). Off, a session sends every message over its link:
    # on, its first message over 3 KB (put, query or reply) makes Zenoh map a 16 MiB pool in the process
    # and in the router (its "transport optimization"), which only the camera frames need
    shared_memory: bool | None = None

    def __post_init__(self) -> None:
        if self.connect is not None:  # "" or () mean "not set", like None
            object.__setattr__(self, "connect", split_endpoints(self.connect) or None)
        object.__setattr__(self, "listen", split_endpoints(self.listen))
        object.__setattr__(self, "cfg", tuple(self.cfg))

    @property
    def endpoints(self) -> Endpoints:
        """The endpoints a session connects to (the default router unless a file or the mode says otherwise)."""
        if self.connect is not None:
            return self.connect
        return () if self.config_file or self.mode == "router" else (DEFAULT_ENDPOINT,)

    def over(self, base: ZenohConfig) -> ZenohConfig:
        """``base`` with every option set here replacing its value (command line over environment)."""
        changes = {f.name: getattr(self, f.name) for f in fields(self) if _is_set(getattr(self, f.name))}
        if "cfg" in changes:
            changes["cfg"] = base.cfg + self.cfg
        return replace(base, **changes)

    def describe(self) -> str:
        """A short human description: the endpoints, or the config file."""
        where = ", ".join(self.endpoints) or (f"the endpoints of {self.config_file}" if self.config_file else "peers")
        return where

    def to_zenoh(self) -> zenoh.Config:
        """The zenoh.Config; raises ConfigError for a file or a value Zenoh refuses."""
        conf = _base(self.config_file)
        if self.config_file is None:
            _insert(conf, "scouting/multicast/enabled", "false")
            _insert(conf, "transport/link/tx/lease", str(LINK_LEASE_MS))
        if self.mode is not None or self.config_file is None:
            _insert(conf, "mode", json.dumps(self.mode or DEFAULT_MODE))
        if self.connect is not None or self.config_file is None:
            _insert(conf, "connect/endpoints", json.dumps(list(self.endpoints)))
        if self.listen:
            _insert(conf, "listen/endpoints", json.dumps(list(self.listen)))
        if self.link_lease_ms is not None:
            _insert(conf, "transport/link/tx/lease", str(self.link_lease_ms))
        if self.user is not None:
            _insert(conf, "transport/auth/usrpwd/user", json.dumps(self.user))
            _insert(conf, "transport/auth/usrpwd/password", json.dumps(self.password or ""))
        if self.shared_memory is not None:
            _insert(conf, "transport/shared_memory/enabled", json.dumps(self.shared_memory))
        for item in self.cfg:
            key, value = parse_cfg(item)
            _insert(conf, key, value, f"--cfg {item}")
        return conf


def split_endpoints(value: str | Endpoints | list[str]) -> Endpoints:
    """Endpoints from ``"a,b"``, ``["a", "b,c"]`` or a tuple: a tuple of non-empty stripped strings."""
    items = [value] if isinstance(value, str) else list(value)
    return tuple(part.strip() for item in items for part in str(item).split(",") if part.strip())


def parse_cfg(item: str) -> tuple[str, str]:
    """``KEY:VALUE`` (as zenohd's ``--cfg``) -> (key, JSON5 value); split at the first colon."""
    key, sep, value = item.partition(":")
    if not sep or not key.strip() or not value.strip():
        raise ConfigError(f"--cfg {item!r}: expected KEY:VALUE, e.g. 'scouting/multicast/enabled:false'")
    return key.strip().strip("/"), value.strip()


def _is_set(value: object) -> bool:
    return value is not None and value != ()


def _base(config_file: str | None) -> zenoh.Config:
    if config_file is None:
        return zenoh.Config()
    try:
        return zenoh.Config.from_file(config_file)
    except Exception as exc:  # ZError, a plain Exception subclass
        raise ConfigError(f"Zenoh config file {config_file}: {explain(exc)}") from exc


def _insert(conf: zenoh.Config, key: str, value: str, what: str | None = None) -> None:
    try:
        conf.insert_json5(key, value)
    except Exception as exc:
        raise ConfigError(f"{what or key}: {explain(exc)}") from exc


# --- Zenoh errors in a few words ------------------------------------------------------------------

_RUST_LOCATION = re.compile(r"\s+at\s+\S+\.rs:\d+\.?\s*$")
_MESSAGE = re.compile(r'msg:\s*"((?:[^"\\]|\\.)*)"')
_STR = re.compile(r'^Str\("((?:[^"\\]|\\.)*)"\)$')
_UNREACHABLE = re.compile(r"Unable to connect to any of")


def explain(exc: BaseException) -> str:
    """A Zenoh error's message without its Rust source location and debug wrappers."""
    text = _RUST_LOCATION.sub("", str(exc).strip()).strip()
    if _UNREACHABLE.search(text):
        return "nothing answers there (is the router running?)"
    if m := _MESSAGE.search(text):
        return m.group(1).replace('\\"', '"').replace("`", "'")
    if m := _STR.match(text):
        return m.group(1)
    return text.rstrip(".!").strip()


# --- sessions --------------------------------------------------------------------------------------

# The Zenoh options of this process's own command line, for sessions opened by code that knows only
# an endpoint (the sim endpoint and the Franka bridge carry a connect string in their configs).
_process_options: ZenohConfig | None = None


_zenoh_logging = False


def set_process_options(config: ZenohConfig | None) -> None:
    """Make ``open_session`` take every option a caller's config leaves unset from ``config``.

    Called once by the ``main()`` of an endpoint process after parsing its command line."""
    global _process_options
    _process_options = config


def open_session(config: ZenohConfig) -> zenoh.Session:
    """Open a session; raise ConfigError for a refused setting, TransportError if nothing can be reached.

    Options this process's command line set (:func:`set_process_options`) fill what ``config`` leaves
    unset. Credentials come from the config or, for processes started by systemd units, from the
    environment variables UNOPUSH_ZENOH_USER / UNOPUSH_ZENOH_PASSWORD (:func:`with_environment_credentials`)."""
    if _process_options is not None:
        config = config.over(_process_options)
    config = with_environment_credentials(config)
    conf = config.to_zenoh()
    _zenoh_logging_from_environment()
    try:
        return zenoh.open(conf)
    except Exception as exc:  # zenoh raises ZError, a plain Exception subclass
        raise TransportError(f"cannot open a Zenoh session to {config.describe()}: {explain(exc)}") from exc


def enable_zenoh_log(log_filter: str) -> None:
    """Zenoh's own log (link losses, lease expiries) for a ``RUST_LOG``-style filter such as
    ``warn,zenoh_transport=debug``, once per process; Zenoh writes it to stdout."""
    global _zenoh_logging
    if log_filter and not _zenoh_logging:
        _zenoh_logging = True
        zenoh.init_log_from_env_or(log_filter)


def _zenoh_logging_from_environment() -> None:
    """Zenoh's own log when ``UNOPUSH_ZENOH_LOG`` holds a filter."""
    enable_zenoh_log(os.environ.get(ENV_ZENOH_LOG, ""))


def with_environment_credentials(config: ZenohConfig, environ: Mapping[str, str] | None = None) -> ZenohConfig:
    """``config`` with the credentials of the environment filling what it leaves unset.

    The user comes from the config, else from UNOPUSH_ZENOH_USER; the password from the config, else
    from UNOPUSH_ZENOH_PASSWORD when that belongs to the same user (so a config file naming the user
    keeps the secret out of the file, in the unit's environment file). Nothing set anywhere: the
    credentials of the Zenoh config file, if any, apply."""
    env = os.environ if environ is None else environ
    env_user = env.get(ENV_USER) or None
    if config.user is None and env_user is None:
        return config
    user = config.user or env_user
    password = config.password
    if password is None and env_user in (None, user):
        password = env.get(ENV_PASSWORD, "")
    return replace(config, user=user, password=password)


def router_config(listen: str, config_file: str | None = None) -> zenoh.Config:
    """A router-mode config listening on ``listen`` (loopback by default), scouting off."""
    conf = ZenohConfig(mode="router", listen=(listen,), config_file=config_file).to_zenoh()
    if config_file is not None:  # the router has always kept these over its file
        _insert(conf, "scouting/multicast/enabled", "false")
        _insert(conf, "transport/link/tx/lease", str(LINK_LEASE_MS))
    return conf


def open_router(listen: str, config_file: str | None = None) -> zenoh.Session:
    try:
        conf = router_config(listen, config_file)
    except ConfigError as exc:
        raise TransportError(f"invalid router configuration: {exc}") from exc
    _zenoh_logging_from_environment()
    try:
        return zenoh.open(conf)
    except Exception as exc:
        raise TransportError(f"cannot start a Zenoh router on {listen}: {explain(exc)}") from exc


def free_tcp_port(host: str = "127.0.0.1") -> int:
    """A TCP port that was free a moment ago (for tests and ad-hoc routers)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]
