"""`unopush track circle|square|letter|waypoints ...`: submit a tracking goal, show progress, print the result."""

from __future__ import annotations

import argparse
import sys

from unopush.client.common import EXIT_UNREACHABLE, Client, add_common, fail
from unopush.client.goals import new_goal_id, run_goal
from unopush.core.trajectories import waypoints_from_csv_text
from unopush.errors import TransportError, UnoPushError


def build_parser():
    p = argparse.ArgumentParser(prog="unopush track", description=__doc__)
    sub = p.add_subparsers(dest="kind", required=True)
    circle = sub.add_parser("circle")
    circle.add_argument("--radius", type=float, default=0.15, help="m (default 0.15)")
    circle.add_argument("--clockwise", action="store_true")
    square = sub.add_parser("square")
    square.add_argument("--side", type=float, default=0.2, help="m (default 0.2)")
    letter = sub.add_parser("letter")
    letter.add_argument("letter", choices=["R", "I", "C", "E"])
    letter.add_argument("--height", type=float, default=0.2, help="m (default 0.2)")
    wp = sub.add_parser("waypoints")
    wp.add_argument("--file", required=True, help="CSV of x,y[,theta] in metres")
    wp.add_argument("--relative", action="store_true", help="anchor at the object's pose instead of the table")
    for s in (circle, square, letter, wp):
        add_common(s)
        src = s.add_mutually_exclusive_group()
        src.add_argument("--model", help="transfer this stored model")
        src.add_argument("--learn", type=int, metavar="N", help="learn from N random pushes first (default 10)")
        s.add_argument("--save-as", help="store the learned model under this name")
        s.add_argument("--no-update", action="store_true", help="no online model update")
        s.add_argument("--L", type=int, default=20, help="MPC horizon (default 20)")
        s.add_argument("--Q", type=int, default=50, help="MPC rollouts (default 50; 0 = greedy)")
        s.add_argument("--seed", type=int, default=0)
        s.add_argument("--speed", type=float, default=0.05, help="pushing speed m/s (default 0.05)")
        s.add_argument("--timeout", type=float, default=900.0, help="s to wait for the result")
        s.add_argument("--goal-id", default=None)
    return p


def goal_from_args(args) -> dict:
    if args.kind == "circle":
        ref = {"kind": "circle", "radius_m": args.radius, "clockwise": args.clockwise}
    elif args.kind == "square":
        ref = {"kind": "square", "side_m": args.side}
    elif args.kind == "letter":
        ref = {"kind": "letter", "letter": args.letter, "height_m": args.height}
    else:
        with open(args.file) as f:
            ref = {"kind": "waypoints", "points": waypoints_from_csv_text(f.read()).points[:, :2].tolist()}
    models = ({"source": "model", "name": args.model} if args.model else
              {"source": "learn", "pushes": args.learn or 10})
    if args.save_as:
        models["save_as"] = args.save_as
    goal = {"schema": 1, "goal_id": args.goal_id or new_goal_id(), "client_id": "cli", "reference": ref,
            "models": models, "online_update": not args.no_update,
            "mpc": {"horizon": args.L, "samples": args.Q, "seed": args.seed}, "speed_mps": args.speed}
    if args.kind == "waypoints" and args.relative:
        goal["anchor"] = "object"
    return goal


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    try:
        goal = goal_from_args(args)
    except (OSError, UnoPushError, ValueError) as exc:
        return fail(str(exc), 2)
    try:
        with Client(args) as client:
            code = run_goal(client, goal, timeout_s=args.timeout, quiet=False)
    except TransportError as exc:
        return fail(str(exc), EXIT_UNREACHABLE)
    sys.stderr.write("\n")
    return code
