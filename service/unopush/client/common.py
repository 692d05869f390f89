"""What every client command shares: --connect/--prefix/--json, a session, exit codes, printing."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from unopush.protocol import DEFAULT_PREFIX, ErrorReply, Keys
from unopush.transport.session import DEFAULT_ENDPOINT, ZenohConfig, open_session

EXIT_OK = 0
EXIT_FAILED = 1        # the request was refused, or the goal did not succeed
EXIT_USAGE = 2         # bad arguments (argparse's own code)
EXIT_UNREACHABLE = 3   # no router, or nothing answered


def add_common(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("--connect", default=DEFAULT_ENDPOINT, help=f"Zenoh router endpoint (default {DEFAULT_ENDPOINT})")
    p.add_argument("--prefix", default=DEFAULT_PREFIX, help=f"robot key prefix (default {DEFAULT_PREFIX})")
    p.add_argument("--json", action="store_true", help="print machine-readable JSON (last line)")
    return p


def parser(prog: str, description: str | None) -> argparse.ArgumentParser:
    return add_common(argparse.ArgumentParser(prog=prog, description=description))


class Client:
    def __init__(self, args: argparse.Namespace):
        self.args = args
        self.keys = Keys(args.prefix)
        self.session = open_session(ZenohConfig(connect=args.connect))

    def get(self, key: str, payload: bytes | None = None, timeout_s: float = 3.0) -> list[bytes]:
        from unopush.transport.aio import get_blocking

        return get_blocking(self.session, key, payload, timeout_s)

    def close(self) -> None:
        self.session.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def error_of(raw: bytes) -> str | None:
    """The error text if a reply is an ErrorReply, else None."""
    try:
        obj = json.loads(raw)
    except ValueError:
        return "reply is not JSON"
    if isinstance(obj, dict) and "error" in obj and set(obj) <= set(ErrorReply.model_fields) | {"schema"}:
        return str(obj["error"])
    return None


def emit(args: argparse.Namespace, human: str, data: dict[str, Any]) -> None:
    if args.json:
        print(json.dumps(data))
    else:
        print(human)


def fail(message: str, code: int = EXIT_FAILED) -> int:
    print(f"error: {message}", file=sys.stderr)
    return code
