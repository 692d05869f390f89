"""`unopush serve`: the long-running control service.

Settings come from the defaults, then ``--service-config FILE``, then the environment
(``UNOPUSH_CONNECT``, ``UNOPUSH_PREFIX``, ``ZENOH_CONFIG``), then the command line. The model store
and the run records go to the user data folder (``$XDG_DATA_HOME/unopush``) unless the file or
``--store``/``--runs`` say otherwise. ``-c/--config``
names a Zenoh config file; an older ``--config service.json`` is still read as ``--service-config``."""

from __future__ import annotations

import argparse
import asyncio
import logging
import signal
from collections.abc import Mapping
from dataclasses import fields

from unopush.client.options import Parser, add_log_level, add_zenoh, component_config, prefix_of, zenoh_config
from unopush.errors import UnoPushError
from unopush.paths import default_runs_dir, default_store_dir, user_path
from unopush.service.app import ControlService
from unopush.service.config import ServiceConfig, load_config
from unopush.service.process_tuning import freeze_startup_heap, tune_before_start
from unopush.transport.aio import AsyncZenoh
from unopush.transport.session import ZenohConfig, open_session
from unopush.typed_config import read_json

log = logging.getLogger("unopush.service")


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = Parser(prog="unopush serve", description=__doc__)
    p.add_argument("--service-config", metavar="FILE", help="ServiceConfig JSON file (see deploy/service.json)")
    add_zenoh(p)
    p.add_argument("--lockstep", action="store_true", help="pace the loop by the simulator's clock")
    p.add_argument("--store", help="directory of the model store")
    p.add_argument("--runs", help="directory of run records")
    add_log_level(p, "INFO")
    args = p.parse_args(argv)
    service_fields = {f.name for f in fields(ServiceConfig)}
    args.zenoh_config, args.service_config = component_config(args.zenoh_config, args.service_config, service_fields,
                                                              "--service-config")
    return args


def overrides(args: argparse.Namespace, environ: Mapping[str, str] | None = None) -> dict:
    """The command line and the environment over the config file: only what they set."""
    out: dict = {}
    zenoh = zenoh_options(zenoh_config(args, environ))
    if zenoh:
        out["zenoh"] = zenoh
    if prefix := prefix_of(args, environ, default=None):
        out["prefix"] = prefix
    if args.lockstep:
        out["loop"] = {"clock": "lockstep"}
    if args.store:
        out["store_dir"] = str(user_path(args.store))
    if args.runs:
        out["runs_dir"] = str(user_path(args.runs))
    return out


def default_dirs(service_config: str | None) -> dict:
    """The user data folder for the store and the records the config file does not place itself."""
    in_file = read_json(service_config) if service_config else {}
    defaults = {"store_dir": default_store_dir, "runs_dir": default_runs_dir}
    return {name: str(where()) for name, where in defaults.items()
            if not (isinstance(in_file, dict) and name in in_file)}


def zenoh_options(config: ZenohConfig) -> dict:
    """The options a ZenohConfig sets, as a ``zenoh`` section of the service config."""
    out: dict = {}
    if config.connect is not None:
        out["connect"] = list(config.connect)
    for name in ("listen", "cfg"):
        if getattr(config, name):
            out[name] = list(getattr(config, name))
    for name in ("mode", "config_file"):
        if getattr(config, name) is not None:
            out[name] = getattr(config, name)
    return out


async def serve(config) -> None:
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    session = await asyncio.to_thread(open_session, config.zenoh)
    az = AsyncZenoh(session, loop)
    service = ControlService(az, config)
    service.declare()
    freeze_startup_heap()
    heartbeat = asyncio.create_task(service.heartbeat())
    log.info("service up on %s prefix %s (%s clock)", config.zenoh.describe(), config.prefix, config.loop.clock)
    print(f"READY service {config.prefix}", flush=True)
    await stop.wait()
    log.info("shutting down")
    heartbeat.cancel()
    await service.shutdown()
    az.close()
    await asyncio.to_thread(session.close)


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    logging.basicConfig(level=args.log_level, format="%(asctime)s service %(levelname)s %(name)s: %(message)s")
    try:
        config = load_config(args.service_config, {**default_dirs(args.service_config), **overrides(args)})
        tune_before_start(config.loop.gil_switch_interval_s, config.loop.malloc_arena_max)
        asyncio.run(serve(config))
    except UnoPushError as exc:
        log.error("%s", exc)
        return 1
    return 0
