"""`unopush models list|show NAME|rm NAME`: the service's model store, over Zenoh."""

from __future__ import annotations

import json

from unopush.client.common import EXIT_FAILED, EXIT_OK, EXIT_UNREACHABLE, Client, emit, error_of, fail, parser
from unopush.errors import TransportError
from unopush.protocol import ModelIndex, ModelRemoveReply, ModelReply, ModelRequest, decode


def main(argv: list[str]) -> int:
    p = parser("unopush models", __doc__)
    p.add_argument("action", choices=["list", "show", "rm"])
    p.add_argument("name", nargs="?")
    args = p.parse_args(argv)
    if args.action != "list" and not args.name:
        return fail(f"models {args.action} needs a NAME", 2)
    try:
        with Client(args) as client:
            k = client.keys
            if args.action == "list":
                replies = client.get(k.models_index)
            elif args.action == "show":
                replies = client.get(k.model(args.name), ModelRequest(name=args.name).to_bytes())
            else:
                replies = client.get(k.models_remove, ModelRequest(name=args.name).to_bytes())
    except TransportError as exc:
        return fail(str(exc), EXIT_UNREACHABLE)
    if not replies:
        return fail("no service answered", EXIT_UNREACHABLE)
    if err := error_of(replies[0]):
        return fail(err)
    if args.action == "list":
        index = decode(ModelIndex, replies[0])
        lines = [f"{m.name:<20} {m.object:<6} {m.pushes:4d} pushes  {m.created}  {m.checksum[:19]}"
                 for m in index.models]
        emit(args, "\n".join(lines) or "no stored models", index.to_dict())
        return EXIT_OK
    if args.action == "show":
        reply = decode(ModelReply, replies[0], max_bytes=64 * 1024 * 1024)
        emit(args, json.dumps(reply.summary.to_dict(), indent=2), reply.to_dict())
        return EXIT_OK
    removed = decode(ModelRemoveReply, replies[0])
    emit(args, "removed" if removed.removed else removed.reason, removed.to_dict())
    return EXIT_OK if removed.removed else EXIT_FAILED
