"""`unopush learn --pushes 10 --save-as NAME`: learn models on the object in front of the robot and store them.

Ctrl-C cancels the goal and exits 130 (exit codes as for `unopush track`)."""

from __future__ import annotations

from unopush.client.common import EXIT_USAGE, Output, parser, run_client
from unopush.client.goals import learning_goal
from unopush.client.options import add_alias
from unopush.client.run_goal import add_follow_options, follow_goal
from unopush.errors import UnoPushError


def main(argv: list[str]) -> int:
    p = parser("unopush learn", __doc__)
    p.add_argument("--pushes", type=int, default=10, help="number of random pushes (default 10)")
    add_alias(p, "--N", dest="pushes", type=int)
    p.add_argument("--save-as", metavar="NAME", help="name of the stored model (required)")
    add_alias(p, "--save", dest="save_as")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--timeout-s", type=float, default=600.0, help="how long to wait for the result (default 600 s)")
    add_alias(p, "--timeout", dest="timeout_s", type=float)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    add_follow_options(p)
    args = p.parse_args(argv)
    args.json = args.json or args.feedback  # the result and errors of an NDJSON stream are JSON too
    if not args.save_as:
        p.error("the following arguments are required: --save-as")
    try:
        goal = learning_goal(args.save_as, pushes=args.pushes, seed=args.seed, client_id="cli")
    except UnoPushError as exc:
        return Output(args.json).error(f"invalid goal: {exc}", "invalid", EXIT_USAGE)
    return run_client(args, lambda client, out: follow_goal(client, goal, out, args, args.timeout_s))
