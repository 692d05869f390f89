"""`unopush learn --pushes 10 --save NAME`: learn models on the object in front of the robot and store them."""

from __future__ import annotations

from unopush.client.common import EXIT_UNREACHABLE, Client, fail, parser
from unopush.client.goals import new_goal_id, run_goal
from unopush.errors import TransportError


def main(argv: list[str]) -> int:
    p = parser("unopush learn", __doc__)
    p.add_argument("--pushes", type=int, default=10, help="number of random pushes (default 10)")
    p.add_argument("--save", required=True, help="name of the stored model")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--timeout", type=float, default=600.0)
    args = p.parse_args(argv)
    goal = {"schema": 1, "goal_id": new_goal_id(), "client_id": "cli", "reference": None,
            "models": {"source": "learn", "pushes": args.pushes, "save_as": args.save},
            "mpc": {"seed": args.seed}}
    try:
        with Client(args) as client:
            return run_goal(client, goal, timeout_s=args.timeout, quiet=False)
    except TransportError as exc:
        return fail(str(exc), EXIT_UNREACHABLE)
