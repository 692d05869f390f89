"""`unopush cancel [GOAL_ID]`: cancel one goal, or every active goal."""

from __future__ import annotations

from unopush.client.common import EXIT_FAILED, EXIT_OK, EXIT_UNREACHABLE, Client, emit, error_of, fail, parser
from unopush.errors import TransportError
from unopush.protocol import CancelReply, CancelRequest, decode


def main(argv: list[str]) -> int:
    p = parser("unopush cancel", __doc__)
    p.add_argument("goal_id", nargs="?", default=None)
    args = p.parse_args(argv)
    try:
        with Client(args) as client:
            replies = client.get(client.keys.goal_cancel, CancelRequest(goal_id=args.goal_id).to_bytes(), 8.0)
    except TransportError as exc:
        return fail(str(exc), EXIT_UNREACHABLE)
    if not replies:
        return fail("no service answered", EXIT_UNREACHABLE)
    if err := error_of(replies[0]):
        return fail(err)
    reply = decode(CancelReply, replies[0])
    emit(args, f"cancelled: {', '.join(reply.cancelled) or 'nothing'} {reply.reason}".strip(), reply.to_dict())
    return EXIT_OK if reply.cancelled else EXIT_FAILED
