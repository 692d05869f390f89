"""`unopush status`: the status of every running process (exit 0 only when the service answers, else 3)."""

from __future__ import annotations

import json

from unopush.client.common import EXIT_OK, EXIT_UNREACHABLE, parser, run_client
from unopush.client.options import add_alias


def main(argv: list[str]) -> int:
    p = parser("unopush status", __doc__)
    p.add_argument("--timeout-s", type=float, default=2.0, help="how long to collect answers (default 2 s)")
    add_alias(p, "--timeout", dest="timeout_s", type=float)
    args = p.parse_args(argv)

    def body(client, out) -> int:
        statuses = {}
        for raw in client.query(client.keys.status_all, timeout_s=args.timeout_s):
            try:  # raw dicts, not ComponentStatus: a diagnostic shows what a misbehaving process sends too
                obj = json.loads(raw)
                statuses[obj["component"]] = obj
            except (ValueError, KeyError, TypeError):
                continue
        lines = []
        for name, st in sorted(statuses.items()):
            timing = ", ".join(f"{k} {v:.2f}" for k, v in st.get("timing", {}).items())
            lines.append(f"{name:<11} {st.get('state', '?'):<20} up {st.get('uptime_s', 0):7.1f} s  {timing}")
        if "service" not in statuses:
            if not out.as_json:
                print("\n".join(lines) or "nothing answered")
            return out.error(f"the service did not answer under {client.prefix}", "no_answer", EXIT_UNREACHABLE,
                             components=statuses)
        out.result("\n".join(lines), {"components": statuses})
        return EXIT_OK

    return run_client(args, body)
