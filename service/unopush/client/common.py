"""What every client command shares: the options, exit codes, printing results and errors.

Plain output: the result on stdout, feedback and ``error: ...`` on stderr. With ``--json``: the
last stdout line is one JSON object, the result or an error ``{"error": "...", "code": "..."}``
(codes below); feedback goes to stderr as JSON lines (see ``unopush.client.progress``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import Any

from unopush.client.api import UnoPushClient, client_from_args
from unopush.client.options import Parser, add_zenoh
from unopush.errors import (
    ConfigError,
    GoalNotActive,
    GoalRejected,
    GoalTimeout,
    NoAnswer,
    ProtocolError,
    ServiceRefused,
    TransportError,
    UnoPushError,
)

EXIT_OK = 0
EXIT_FAILED = 1        # the request was refused, or the goal did not succeed
EXIT_USAGE = 2         # bad arguments or configuration (argparse's own code)
EXIT_UNREACHABLE = 3   # no router, or nothing answered
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT), after cancelling what was running

# error class -> (the "code" of a JSON error, exit code); the first match wins
ERRORS: tuple[tuple[type[UnoPushError], str, int], ...] = (
    (ConfigError, "config", EXIT_USAGE),
    (GoalRejected, "rejected", EXIT_FAILED),
    (GoalNotActive, "not_active", EXIT_FAILED),
    (GoalTimeout, "timeout", EXIT_UNREACHABLE),
    (ServiceRefused, "refused", EXIT_FAILED),
    (NoAnswer, "no_answer", EXIT_UNREACHABLE),
    (TransportError, "unreachable", EXIT_UNREACHABLE),
    (ProtocolError, "protocol", EXIT_FAILED),
    (UnoPushError, "error", EXIT_FAILED),
)


def add_common(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    add_zenoh(p)
    p.add_argument("--json", action="store_true", help="print one JSON object (result or error) as the last line")
    return p


def parser(prog: str, description: str | None) -> Parser:
    return add_common(Parser(prog=prog, description=description,  # type: ignore[return-value]
                             formatter_class=argparse.RawDescriptionHelpFormatter))


class Output:
    """Printing a result or an error, plain or as JSON."""

    def __init__(self, as_json: bool):
        self.as_json = as_json

    def result(self, human: str, data: dict[str, Any]) -> None:
        print(json.dumps(data) if self.as_json else human, flush=True)

    def error(self, message: str, code: str, exit_code: int = EXIT_FAILED, **extra: Any) -> int:
        if self.as_json:
            print(json.dumps({"error": message, "code": code, **extra}), flush=True)
        else:
            print(f"error: {message}", file=sys.stderr, flush=True)
        return exit_code

    def exception(self, exc: UnoPushError) -> int:
        """The error line of one of our errors, with its exit code."""
        code, exit_code = next((c, e) for cls, c, e in ERRORS if isinstance(exc, cls))
        extra: dict[str, Any] = {}
        if isinstance(exc, GoalRejected):  # the service's own code: busy, invalid, unknown_model, ...
            code, extra = exc.code, {"goal_id": exc.goal_id, "status": "rejected", "reason": exc.reason}
        elif isinstance(exc, GoalTimeout | GoalNotActive):
            extra = {"goal_id": exc.goal_id}
        return self.error(str(exc), code, exit_code, **extra)


def run_client(args: argparse.Namespace, body: Callable[[UnoPushClient, Output], int]) -> int:
    """Open a client with the parsed options, run ``body``, turn our errors into their exit codes."""
    out = Output(getattr(args, "json", False))
    try:
        with client_from_args(args) as client:
            return body(client, out)
    except UnoPushError as exc:
        return out.exception(exc)


class Client(UnoPushClient):
    """An open UnoPushClient built from parsed options (``connect``/``prefix``, as the studies build them)."""

    def __init__(self, args: argparse.Namespace):
        base = client_from_args(args)
        super().__init__(prefix=base.prefix, zenoh_options=base.zenoh, client_id=base.client_id)
        self.args = args
        self.open()

    def get(self, key: str, payload: bytes | None = None, timeout_s: float = 3.0) -> list[bytes]:
        return self.query(key, payload, timeout_s)
