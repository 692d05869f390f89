"""The `unopush` command line: one entry point, sub-commands dispatched to their own modules.

Each sub-command lives in its own module with a ``main(argv) -> int`` so that importing the CLI stays
cheap (no PyBullet or Zenoh import for ``unopush bench mpc``).
"""

from __future__ import annotations

import importlib
import sys

# sub-command -> module with main(argv) -> int
COMMANDS: dict[str, tuple[str, str]] = {
    "bench": ("unopush.bench.cli", "micro-benchmarks printing JSON (mpc, tick, sim, perception)"),
    "study": ("unopush.bench.study", "closed-loop precision studies printing JSON"),
    "sim": ("unopush_sim.cli", "the PyBullet endpoint process and its scene control (reset, truth)"),
    "franka": ("unopush.franka.cli", "the Franka robot endpoint (franky/libfranka)"),
    "router": ("unopush.service.router_main", "a Zenoh router in a Python session"),
    "serve": ("unopush.service.main", "the control service (20 Hz loop, goals, model store)"),
    "up": ("unopush.service.up", "the whole stack as supervised children"),
    "demo": ("unopush.service.demo", "the embedded default: learn on X, track a circle with A"),
    "track": ("unopush.client.track", "submit a tracking goal and wait for its result"),
    "learn": ("unopush.client.learn", "learn models on the object in front of the robot and save them"),
    "status": ("unopush.client.status", "print the status of the running processes"),
    "cancel": ("unopush.client.cancel", "cancel one goal or all goals"),
    "models": ("unopush.client.models", "list, show or remove stored models"),
}


def _usage() -> str:
    lines = ["usage: unopush <command> [options]", "", "commands:"]
    lines += [f"  {name:<8} {help_}" for name, (_, help_) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"unopush: unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0])
    return int(module.main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
