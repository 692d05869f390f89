"""`unopush up`: the whole stack (router, sim endpoint, perception sidecar, service) until Ctrl-C.

`unopush up --franka HOST [--franka-config FILE]`: the Franka bridge instead of the sim, the service in
wall-clock mode, poses from the perception sidecar (required there: without it `up` stops with an error).
The real camera endpoint (camera/<cam>/image + camera/<cam>/info, docs/protocol.md) is not started
here: run it next to the stack. Relative paths are relative to the current directory.

A child that exits while `up` runs is restarted alone after a back-off (1 s, doubling up to 16 s; a
child up for 60 s starts again at 1 s); after ``--max-restarts`` restarts of one child within 5 minutes
(default 5; 0: the first exit stops the stack) its next exit stops the whole stack with exit code 1."""

from __future__ import annotations

import os
import signal
import threading
from dataclasses import replace
from pathlib import Path

from unopush.client.options import ENV_CONNECT, ENV_PREFIX, Parser, prefix_of
from unopush.errors import UnoPushError
from unopush.paths import default_runs_dir, default_store_dir, user_path
from unopush.protocol import DEFAULT_PREFIX
from unopush.stack.restart import RestartPolicy, supervise
from unopush.stack.supervisor import Stack, StackConfig
from unopush.transport.session import DEFAULT_ENDPOINT

UP_MAX_RESTARTS = 5
UP_RESTARTS = RestartPolicy(max_restarts=UP_MAX_RESTARTS)  # what `up` uses; Stack alone restarts nothing


def _path(value: str | None) -> Path | None:
    return user_path(value) if value else None


def main(argv: list[str]) -> int:
    p = Parser(prog="unopush up", description=__doc__)
    p.add_argument("-l", "--listen", help=f"the router's endpoint, where every child connects (${ENV_CONNECT}; "
                   f"default {DEFAULT_ENDPOINT})")
    p.add_argument("--prefix", help=f"robot key prefix (${ENV_PREFIX}; default {DEFAULT_PREFIX})")
    p.add_argument("--sim", action="store_true", default=True, help="PyBullet endpoint (the default)")
    p.add_argument("--franka", metavar="HOST", help="the Franka bridge for the robot at HOST instead of the sim")
    p.add_argument("--franka-config", help="FrankaConfig JSON file (docs/franka.md)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", dest="lockstep", action="store_true", default=True)
    mode.add_argument("--realtime", dest="lockstep", action="store_false")
    p.add_argument("--object", default="X", help="built-in object name or an object spec JSON file")
    p.add_argument("--truth-as-pose", action="store_true", help="no perception: the sim publishes true poses")
    p.add_argument("--no-camera", action="store_true", help="the sim renders no frames (no perception then: "
                   "true poses, fast)")
    p.add_argument("--perception-binary", metavar="PATH", help="the uno-perception sidecar (default: "
                   "$UNOPUSH_PERCEPTION_BIN, then uno-perception on PATH, then a source checkout's build/)")
    p.add_argument("--tags", metavar="FILE", help="the sidecar's tag map (default: the one `unopush objects add` "
                   "writes in the user config folder if it exists, else the shipped map)")
    p.add_argument("--store", help=f"directory of the model store (default {default_store_dir()})")
    p.add_argument("--runs", help=f"directory of run records (default {default_runs_dir()})")
    p.add_argument("--max-restarts", type=int, default=UP_MAX_RESTARTS, metavar="N",
                   help=f"restarts of one crashed child within {UP_RESTARTS.window_s:.0f} s before `up` stops the "
                   f"stack (default {UP_MAX_RESTARTS}; 0: the first exit of a child stops it)")
    args = p.parse_args(argv)
    if args.max_restarts < 0:
        p.error("--max-restarts must be >= 0")
    if args.franka and (args.truth_as_pose or args.no_camera):
        p.error("--truth-as-pose and --no-camera are sim options: with --franka poses come from perception")
    listen = args.listen or os.environ.get(ENV_CONNECT) or DEFAULT_ENDPOINT
    config = StackConfig(listen=listen, prefix=prefix_of(args), lockstep=args.lockstep, object=args.object,
                         perception=False if args.truth_as_pose else None, camera=not args.no_camera,
                         perception_binary=_path(args.perception_binary), tags_file=_path(args.tags),
                         store_dir=_path(args.store) or default_store_dir(),
                         runs_dir=_path(args.runs) or default_runs_dir(), franka_host=args.franka,
                         franka_config=_path(args.franka_config),
                         restart=replace(UP_RESTARTS, max_restarts=args.max_restarts))
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        stack = Stack(config)
    except UnoPushError as exc:
        print(f"unopush up: {exc}", flush=True)
        return 1
    try:
        stack.start()
        print(f"READY up {stack.endpoint} {config.prefix} (Ctrl-C stops everything)", flush=True)
        return supervise(stack, stop, lambda line: print(f"unopush up: {line}", flush=True))
    except UnoPushError as exc:
        print(f"unopush up: {exc}", flush=True)
        return 1
    finally:
        stack.stop()
