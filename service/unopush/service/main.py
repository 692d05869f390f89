"""`unopush serve`: the long-running control service."""

from __future__ import annotations

import argparse
import asyncio
import logging
import signal

from unopush.errors import UnoPushError
from unopush.service.app import ControlService
from unopush.service.config import load_config
from unopush.transport.aio import AsyncZenoh
from unopush.transport.session import open_session

log = logging.getLogger("unopush.service")


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="unopush serve", description=__doc__)
    p.add_argument("--config", help="JSON config file (see deploy/service.json)")
    p.add_argument("--connect", help="Zenoh endpoint of the router, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--prefix", help="key prefix of the robot, e.g. uno/panda")
    p.add_argument("--lockstep", action="store_true", help="pace the loop by the simulator's clock")
    p.add_argument("--store", help="directory of the model store")
    p.add_argument("--runs", help="directory of run records")
    p.add_argument("-v", "--verbose", action="store_true")
    return p.parse_args(argv)


def overrides(args: argparse.Namespace) -> dict:
    out: dict = {}
    if args.connect:
        out["zenoh"] = {"connect": args.connect}
    if args.prefix:
        out["prefix"] = args.prefix
    if args.lockstep:
        out["loop"] = {"clock": "lockstep"}
    if args.store:
        out["store_dir"] = args.store
    if args.runs:
        out["runs_dir"] = args.runs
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
    heartbeat = asyncio.create_task(service.heartbeat())
    log.info("service up on %s prefix %s (%s clock)", config.zenoh.connect, config.prefix, config.loop.clock)
    print(f"READY service {config.prefix}", flush=True)
    await stop.wait()
    log.info("shutting down")
    heartbeat.cancel()
    await service.shutdown()
    az.close()
    await asyncio.to_thread(session.close)


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(asctime)s service %(levelname)s %(name)s: %(message)s")
    try:
        config = load_config(args.config, overrides(args))
        asyncio.run(serve(config))
    except UnoPushError as exc:
        log.error("%s", exc)
        return 1
    return 0
