"""`unopush cancel [GOAL_ID]`: cancel one goal, or every active goal.

Exit codes: 0 cancelled, 1 no such active goal, 3 no router or no service."""

from __future__ import annotations

from unopush.client.common import EXIT_OK, parser, run_client


def main(argv: list[str]) -> int:
    p = parser("unopush cancel", __doc__)
    p.add_argument("goal_id", nargs="?", default=None, help="the goal to cancel (default: every active goal)")
    args = p.parse_args(argv)

    def body(client, out) -> int:
        cancelled = client.cancel(args.goal_id)
        out.result(f"cancelled: {', '.join(cancelled)}", {"cancelled": cancelled})
        return EXIT_OK

    return run_client(args, body)
