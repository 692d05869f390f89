"""`unopush status`: the status of every running process (exit 0 only when the service answers)."""

from __future__ import annotations

import json

from unopush.client.common import EXIT_OK, EXIT_UNREACHABLE, Client, fail, parser
from unopush.errors import TransportError


def main(argv: list[str]) -> int:
    p = parser("unopush status", __doc__)
    p.add_argument("--timeout", type=float, default=2.0)
    args = p.parse_args(argv)
    try:
        with Client(args) as client:
            replies = client.get(client.keys.status_all, timeout_s=args.timeout)
    except TransportError as exc:
        return fail(str(exc), EXIT_UNREACHABLE)
    statuses = {}
    for raw in replies:
        try:
            obj = json.loads(raw)
            statuses[obj["component"]] = obj
        except (ValueError, KeyError, TypeError):
            continue
    if args.json:
        print(json.dumps({"components": statuses}))
    else:
        for name, st in sorted(statuses.items()):
            timing = ", ".join(f"{k} {v:.2f}" for k, v in st.get("timing", {}).items())
            print(f"{name:<11} {st.get('state', '?'):<20} up {st.get('uptime_s', 0):7.1f} s  {timing}")
        if not statuses:
            print("nothing answered")
    return EXIT_OK if "service" in statuses else fail("the service did not answer", EXIT_UNREACHABLE)
