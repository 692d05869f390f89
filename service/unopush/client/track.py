"""`unopush track circle|square|letter|waypoints ...`: submit a tracking goal, show progress, print the result.

Ctrl-C cancels the goal and exits 130. Exit codes: 0 succeeded, 1 rejected or not succeeded,
2 bad arguments, 3 no router / no service / no result in time, 130 interrupted.
"""

from __future__ import annotations

import argparse

from unopush.client.common import EXIT_USAGE, Output, add_common, run_client
from unopush.client.goals import tracking_goal
from unopush.client.options import Parser, add_alias
from unopush.client.run_goal import add_follow_options, follow_goal
from unopush.core.trajectories import waypoint_rows_from_csv_text
from unopush.errors import UnoPushError
from unopush.protocol import Goal

# `--relative MODE` -> the goal's anchor (docs/protocol.md)
RELATIVE_ANCHORS = {"translate": "object_position", "turn": "object"}


def build_parser() -> Parser:
    p = Parser(prog="unopush track", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="kind", required=True, metavar="{circle,square,letter,waypoints}")
    circle = sub.add_parser("circle", help="a circle anchored at the object")
    circle.add_argument("--radius-m", type=float, default=0.15, help="m (default 0.15)")
    add_alias(circle, "--radius", dest="radius_m", type=float)
    circle.add_argument("--clockwise", action="store_true")
    square = sub.add_parser("square", help="a square anchored at the object")
    square.add_argument("--side-m", type=float, default=0.2, help="m (default 0.2)")
    add_alias(square, "--side", dest="side_m", type=float)
    letter = sub.add_parser("letter", help="one of the letters R, I, C, E")
    letter.add_argument("letter", choices=["R", "I", "C", "E"])
    letter.add_argument("--height-m", type=float, default=0.2, help="m (default 0.2)")
    add_alias(letter, "--height", dest="height_m", type=float)
    wp = sub.add_parser("waypoints", help="waypoints from a CSV file")
    wp.add_argument("--file", required=True,
                    help="CSV of x,y[,theta] (m, m, rad); a theta column is the heading wanted at each waypoint")
    wp.add_argument("--relative", nargs="?", const="turn", choices=RELATIVE_ANCHORS, default=None,
                    help="start the path at the object instead of the table's origin: 'translate' moves it "
                         "there, directions as in the file; 'turn' (bare --relative) also turns it so its "
                         "first heading (theta, else the first segment) lies along the object's heading")
    for s in (circle, square, letter, wp):
        _add_goal_options(s)
    return p


def _add_goal_options(s: argparse.ArgumentParser) -> None:
    add_common(s)
    src = s.add_mutually_exclusive_group()
    src.add_argument("--model", help="transfer this stored model")
    src.add_argument("--learn", type=int, metavar="PUSHES",
                     help="learn from this many random pushes first (the default, with 10)")
    s.add_argument("--save-as", metavar="NAME", help="store the learned model under this name")
    add_alias(s, "--save", dest="save_as")
    s.add_argument("--no-update", action="store_true", help="no online model update")
    s.add_argument("--horizon", type=int, default=20, help="MPC horizon L (default 20)")
    add_alias(s, "--L", dest="horizon", type=int)
    s.add_argument("--samples", type=int, default=50, help="MPC rollouts Q (default 50; 0 = greedy)")
    add_alias(s, "--Q", dest="samples", type=int)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--speed-mps", type=float, default=0.05, help="pushing speed m/s (default 0.05)")
    add_alias(s, "--speed", dest="speed_mps", type=float)
    s.add_argument("--timeout-s", type=float, default=900.0, help="how long to wait for the result (default 900 s)")
    add_alias(s, "--timeout", dest="timeout_s", type=float)
    s.add_argument("--goal-id", default=None)
    s.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    add_follow_options(s)


def reference_of(args: argparse.Namespace) -> dict:
    if args.kind == "circle":
        return {"kind": "circle", "radius_m": args.radius_m, "clockwise": args.clockwise}
    if args.kind == "square":
        return {"kind": "square", "side_m": args.side_m}
    if args.kind == "letter":
        return {"kind": "letter", "letter": args.letter, "height_m": args.height_m}
    with open(args.file) as f:
        return {"kind": "waypoints", "points": waypoint_rows_from_csv_text(f.read()).tolist()}


def goal_from_args(args: argparse.Namespace) -> Goal:
    return tracking_goal(reference_of(args), model=args.model, learn_pushes=args.learn or 10, save_as=args.save_as,
                         online_update=not args.no_update, horizon=args.horizon, samples=args.samples,
                         seed=args.seed, speed_mps=args.speed_mps,
                         anchor=RELATIVE_ANCHORS.get(args.relative) if args.kind == "waypoints" else None,
                         goal_id=args.goal_id, client_id="cli")


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    args.json = args.json or args.feedback  # the result and errors of an NDJSON stream are JSON too
    try:
        goal = goal_from_args(args)
    except (OSError, UnoPushError, ValueError) as exc:
        return Output(args.json).error(f"invalid goal: {exc}", "invalid", EXIT_USAGE)
    return run_client(args, lambda client, out: follow_goal(client, goal, out, args, args.timeout_s))
