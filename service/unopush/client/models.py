"""`unopush models list|show NAME|rm NAME`: the service's model store, over Zenoh."""

from __future__ import annotations

import json

from unopush.client.common import EXIT_FAILED, EXIT_OK, parser, run_client
from unopush.protocol import ModelIndex


def main(argv: list[str]) -> int:
    p = parser("unopush models", __doc__)
    p.add_argument("action", choices=["list", "show", "rm"])
    p.add_argument("name", nargs="?")
    args = p.parse_args(argv)
    if args.action != "list" and not args.name:
        p.error(f"models {args.action} needs a NAME")

    def body(client, out) -> int:
        if args.action == "list":
            models = client.models()
            lines = [f"{m.name:<20} {m.object:<6} {m.pushes:4d} pushes  {m.created}  {m.checksum[:19]}"
                     for m in models]
            out.result("\n".join(lines) or "no stored models", ModelIndex(models=models).to_dict())
            return EXIT_OK
        if args.action == "show":
            reply = client.model(args.name)
            out.result(json.dumps(reply.summary.to_dict(), indent=2), reply.to_dict())
            return EXIT_OK
        removed = client.remove_model(args.name)
        if not removed.removed:
            return out.error(removed.reason or f"model {args.name!r} not removed", "not_removed", EXIT_FAILED,
                             name=args.name)
        out.result("removed", removed.to_dict())
        return EXIT_OK

    return run_client(args, body)
