"""The process life of a robot endpoint (sim or Franka bridge): start it, print the READY line, serve
until SIGINT/SIGTERM or until its worker thread ends, then stop it (which stops the robot first)."""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable
from typing import Protocol

from unopush.errors import TransportError

EXIT_CLEAN, EXIT_NO_ROUTER = 0, 3


class Startable(Protocol):
    def start(self) -> None: ...

    def stop(self) -> None: ...


def serve_until_signal(name: str, endpoint: Startable, ready_line: str, alive: Callable[[], bool],
                       on_started: Callable[[], None] | None = None) -> int:
    """Run ``endpoint`` until a signal or until ``alive()`` turns false. Returns 0, or 3 when it
    cannot reach the Zenoh router (the error is printed as ``unopush <name>: ...``)."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        endpoint.start()
    except TransportError as exc:
        print(f"unopush {name}: {exc}", file=sys.stderr)
        return EXIT_NO_ROUTER
    if on_started is not None:
        on_started()
    print(ready_line, flush=True)
    try:
        while not stop.is_set() and alive():
            stop.wait(0.2)
    finally:
        endpoint.stop()
    return EXIT_CLEAN
