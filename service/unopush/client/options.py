"""The command-line options every UNO Push command shares, and their one reading order.

Zenoh options are zenohd's: ``-e/--connect`` and ``-l/--listen`` (repeatable, or comma-separated),
``-m/--mode``, ``-c/--zenoh-config FILE`` (a Zenoh JSON5 config; ``--config`` is the older name) and
``--cfg KEY:VALUE`` (repeatable, JSON5 value). Every value is read as: command line > environment >
config file > default, with the environment variables ``UNOPUSH_CONNECT`` (endpoints),
``UNOPUSH_PREFIX`` (key prefix) and ``ZENOH_CONFIG`` (config file), and the credentials
``UNOPUSH_ZENOH_USER`` / ``UNOPUSH_ZENOH_PASSWORD``: the ones the deploy/ environment files set.

Logging is ``--log-level LEVEL`` everywhere, with ``-v/--verbose`` an alias of ``--log-level DEBUG``.
Options are words with the unit as suffix (``--horizon``, ``--samples``, ``--pushes``,
``--radius-m``, ``--timeout-s``); the older spellings (``--L``, ``--Q``, ``--N``, ``--radius``,
``--timeout``, ...) are kept as hidden aliases so scripts keep working (:func:`add_alias`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

from unopush.errors import ConfigError
from unopush.protocol import DEFAULT_PREFIX
from unopush.transport.session import DEFAULT_ENDPOINT, MODES, ZenohConfig, parse_cfg, split_endpoints

ENV_CONNECT = "UNOPUSH_CONNECT"
ENV_PREFIX = "UNOPUSH_PREFIX"
ENV_ZENOH_CONFIG = "ZENOH_CONFIG"
LOG_LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR")
# top-level keys of a Zenoh config (zenoh 1.x); a file with other keys is not a Zenoh config
ZENOH_CONFIG_KEYS = frozenset({
    "id", "metadata", "mode", "region_name", "gateway", "connect", "listen", "open", "scouting", "timestamping",
    "queries_default_timeout", "routing", "aggregation", "qos", "transport", "adminspace", "namespace",
    "downsampling", "access_control", "low_pass_filter", "stats", "plugins_loading", "plugins"})


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are a JSON object on stdout when ``--json`` was given
    (``{"error": ..., "code": "usage"}``, exit 2), and plain text on stderr otherwise."""

    json_errors = False

    def parse_known_args(self, args: Sequence[str] | None = None, namespace: Any = None):  # type: ignore[override]
        argv = list(sys.argv[1:] if args is None else args)
        if "--json" in argv:
            self.json_errors = True
        return super().parse_known_args(argv, namespace)

    def error(self, message: str) -> NoReturn:
        if self.json_errors:
            self.print_usage(sys.stderr)
            print(json.dumps({"error": f"{self.prog}: {message}", "code": "usage"}), flush=True)
            self.exit(2)
        super().error(message)


def add_alias(parser: argparse.ArgumentParser | argparse._ArgumentGroup, *names: str, dest: str,
              **kwargs: Any) -> None:
    """A hidden older spelling of an option: same ``dest``, not in --help, no default of its own."""
    parser.add_argument(*names, dest=dest, help=argparse.SUPPRESS, default=argparse.SUPPRESS, **kwargs)


def add_zenoh(parser: argparse.ArgumentParser, *, listen: bool = True, prefix: bool = True) -> None:
    """``-e -l -m -c --cfg`` (and ``--prefix``); read them back with :func:`zenoh_config` / :func:`prefix_of`."""
    g = parser.add_argument_group("Zenoh (command line > environment > config file > default)")
    g.add_argument("-e", "--connect", action="append", metavar="ENDPOINT",
                   help=f"router or peer endpoint, repeatable or comma-separated (${ENV_CONNECT}; "
                   f"default {DEFAULT_ENDPOINT} unless a config file is given)")
    if listen:
        g.add_argument("-l", "--listen", action="append", metavar="ENDPOINT",
                       help="endpoint to listen on, repeatable (peer or router mode)")
    g.add_argument("-m", "--mode", choices=MODES, dest="zenoh_mode", help="Zenoh session mode (default client)")
    g.add_argument("-c", "--zenoh-config", "--config", metavar="FILE", dest="zenoh_config",
                   help=f"Zenoh JSON5 config file, replacing the built-in defaults (${ENV_ZENOH_CONFIG})")
    g.add_argument("--cfg", action="append", metavar="KEY:VALUE", type=_cfg_item,
                   help="one Zenoh config change, e.g. 'transport/link/tx/lease:2000' (JSON5 value), repeatable")
    if prefix:
        g.add_argument("--prefix", help=f"robot key prefix (${ENV_PREFIX}; default {DEFAULT_PREFIX})")


def _cfg_item(item: str) -> str:
    try:
        parse_cfg(item)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc
    return item


def zenoh_config(args: argparse.Namespace, environ: Mapping[str, str] | None = None) -> ZenohConfig:
    """The ZenohConfig of parsed options (attributes missing or None are unset), over the environment.

    ``args.connect`` may also be a plain string (older callers building a Namespace by hand)."""
    from_args = ZenohConfig(connect=_endpoints(getattr(args, "connect", None)),
                            listen=_endpoints(getattr(args, "listen", None)) or (),
                            mode=getattr(args, "zenoh_mode", None), config_file=getattr(args, "zenoh_config", None),
                            cfg=tuple(getattr(args, "cfg", None) or ()))
    return from_args.over(environment(environ))


def environment(environ: Mapping[str, str] | None = None) -> ZenohConfig:
    """The Zenoh options of the environment: ``UNOPUSH_CONNECT`` and ``ZENOH_CONFIG``."""
    env = os.environ if environ is None else environ
    return ZenohConfig(connect=_endpoints(env.get(ENV_CONNECT)) or None, config_file=env.get(ENV_ZENOH_CONFIG) or None)


def prefix_of(args: argparse.Namespace, environ: Mapping[str, str] | None = None,
              default: str | None = DEFAULT_PREFIX) -> str | None:
    """``--prefix``, else ``UNOPUSH_PREFIX``, else ``default`` (None: leave it to a config file)."""
    env = os.environ if environ is None else environ
    return getattr(args, "prefix", None) or env.get(ENV_PREFIX) or default


def _endpoints(value: str | Sequence[str] | None) -> tuple[str, ...] | None:
    return None if not value else split_endpoints(value)


def add_log_level(parser: argparse.ArgumentParser, default: str) -> None:
    """``--log-level LEVEL`` (default ``default``) and ``-v/--verbose`` = ``--log-level DEBUG``."""
    parser.add_argument("--log-level", type=str.upper, choices=LOG_LEVELS, default=default,
                        help=f"logging threshold (default {default})")
    parser.add_argument("-v", "--verbose", dest="log_level", action="store_const", const="DEBUG",
                        help="the same as --log-level DEBUG")


def component_config(zenoh_file: str | None, explicit: str | None, fields: set[str], flag: str) -> tuple[str | None,
                                                                                                       str | None]:
    """(Zenoh config file, component config file) from ``-c/--zenoh-config`` and the component's own flag.

    ``--config`` used to name the component's own JSON file (``unopush serve --config service.json``);
    such a file (a JSON object with keys of the component's config that Zenoh does not know) is still
    taken as that, with a note on stderr, so the deployed units keep working."""
    if zenoh_file is None or explicit is not None or not _is_component_file(zenoh_file, fields):
        return zenoh_file, explicit
    print(f"note: --config {zenoh_file} looks like a {flag} file, not a Zenoh config; reading it as {flag} "
          f"(--config now names a Zenoh config file)", file=sys.stderr)
    return None, zenoh_file


def _is_component_file(path: str, fields: set[str]) -> bool:
    if Path(path).suffix.lower() in (".json5", ".yaml", ".yml"):
        return False
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and bool(set(data) & fields) and not set(data) <= ZENOH_CONFIG_KEYS
