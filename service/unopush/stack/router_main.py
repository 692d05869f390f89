"""`unopush router`: a Zenoh router inside a Python session (no zenohd binary needed).

``-c/--zenoh-config FILE`` (older name ``--config``) is the router's JSON5 config, e.g. deploy/router.json5
with authentication and access control; ``--listen`` replaces the endpoints it lists."""

from __future__ import annotations

import argparse
import logging
import signal
import threading

from unopush.errors import UnoPushError
from unopush.transport.session import open_router

log = logging.getLogger("unopush.router")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="unopush router", description=__doc__)
    parser.add_argument("--listen", default="tcp/127.0.0.1:7447", help="Zenoh endpoint to listen on")
    parser.add_argument("-c", "--zenoh-config", "--config", dest="config", metavar="FILE", default=None,
                        help="json5 router config (e.g. deploy/router.json5)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s router %(levelname)s %(message)s")
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        session = open_router(args.listen, args.config)
    except UnoPushError as exc:
        log.error("%s", exc)
        return 1
    log.info("router listening on %s (zid %s)", args.listen, session.zid())
    print(f"READY router {args.listen}", flush=True)
    stop.wait()
    session.close()
    log.info("router stopped")
    return 0
