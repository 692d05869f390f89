"""`unopush view`: a Foxglove live view — foxglove-sdk's WebSocket server on a local port, streaming the
run record's channels (docs/records.md) from the stack's Zenoh messages while goals run.

Open it in Foxglove with "Open connection" → "Foxglove WebSocket" → ``ws://127.0.0.1:8765``.
"""

from __future__ import annotations

import logging
import signal
import threading

from unopush.client.options import Parser, add_log_level, add_zenoh, prefix_of, zenoh_config

DEFAULT_PORT = 8765
DEFAULT_HOST = "127.0.0.1"
PATH_EVERY_S = 1.0


def main(argv: list[str]) -> int:
    p = Parser(prog="unopush view", description=__doc__)
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"WebSocket port (default {DEFAULT_PORT}; 0: any)")
    p.add_argument("--host", default=DEFAULT_HOST,
                   help=f"address to bind (default {DEFAULT_HOST}: this machine only)")
    add_zenoh(p, listen=False)
    add_log_level(p, "WARNING")
    args = p.parse_args(argv)
    logging.basicConfig(level=args.log_level, format="%(asctime)s %(name)s %(levelname)s %(message)s")

    import foxglove

    from unopush.protocol import Keys
    from unopush.service.record_channels import RunChannels
    from unopush.transport.session import open_session
    from unopush.view.bridge import LiveBridge

    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    session = open_session(zenoh_config(args))
    context = foxglove.Context()
    server = foxglove.start_server(name="unopush", host=args.host, port=args.port, context=context)
    bridge = LiveBridge(session, Keys(prefix_of(args)), RunChannels(context)).start()
    print(f"READY unopush view on ws://{args.host}:{server.port} (Foxglove: Open connection → Foxglove WebSocket)",
          flush=True)
    try:
        while not stop.wait(PATH_EVERY_S):
            bridge.tick()
    finally:
        bridge.close()
        server.stop()
        session.close()
    return 0
