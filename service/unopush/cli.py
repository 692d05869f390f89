"""The `unopush` command line: one entry point, sub-commands dispatched to their own modules.

Each sub-command lives in its own module with a ``main(argv) -> int``; the dispatch functions below
import it only when it runs, so that importing the CLI stays cheap (no PyBullet or Zenoh import for
``unopush bench mpc``).
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable

Main = Callable[[list[str]], int]
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report it
EXIT_MISSING_EXTRA = 2
# optional dependencies a command may import when it runs: top-level module -> (what it is, the extra)
EXTRAS = {"pybullet": ("PyBullet", "sim"), "pybullet_data": ("PyBullet", "sim"), "franky": ("franky", "franka"),
          "pyrealsense2": ("pyrealsense2", "realsense")}


def missing_extra(exc: ModuleNotFoundError) -> str | None:
    """The install hint when ``exc`` is a missing optional dependency, else None."""
    top = (exc.name or "").split(".")[0]
    if top not in EXTRAS:
        return None
    what, extra = EXTRAS[top]
    return f"{what} is not installed: pip install 'unopush[{extra}]'"


def _bench() -> Main:
    from unopush.bench.cli import main
    return main


def _study() -> Main:
    from unopush.bench.study import main
    return main


def _sim() -> Main:
    from unopush_sim.cli import main
    return main


def _franka() -> Main:
    from unopush.franka.cli import main
    return main


def _camera() -> Main:
    from unopush.camera.cli import main
    return main


def _calibrate() -> Main:
    from unopush.calibration.cli import main
    return main


def _router() -> Main:
    from unopush.stack.router_main import main
    return main


def _serve() -> Main:
    from unopush.service.main import main
    return main


def _up() -> Main:
    from unopush.stack.up import main
    return main


def _demo() -> Main:
    from unopush.stack.demo import main
    return main


def _view() -> Main:
    from unopush.view.cli import main
    return main


def _track() -> Main:
    from unopush.client.track import main
    return main


def _learn() -> Main:
    from unopush.client.learn import main
    return main


def _status() -> Main:
    from unopush.client.status import main
    return main


def _cancel() -> Main:
    from unopush.client.cancel import main
    return main


def _models() -> Main:
    from unopush.client.models import main
    return main


def _objects(argv: list[str]) -> int:
    """``unopush objects random|add ...``: seeded random object specs (sim/unopush_sim/random_objects.py),
    a new object onboarded (sim/unopush_sim/onboarding.py)."""
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: unopush objects random --seed S --count K --out DIR\n"
              "       unopush objects add SPEC.json [--tags FILE] [--out-tag PNG]\n\n"
              "  random   write K seeded random object specs (boxes, cylinders, L/T shapes, prisms) into DIR\n"
              "  add      validate a spec, enter its tag in the user's tag map, write the printable tag")
        return 0 if argv else 2
    if argv[0] == "add":
        from unopush_sim.onboarding import main as add_main

        return add_main(argv[1:])
    if argv[0] != "random":
        print(f"unopush objects: unknown sub-command {argv[0]!r} (have: random, add)", file=sys.stderr)
        return 2
    from unopush_sim.random_objects import main

    return main(argv[1:])


# sub-command -> (the function importing its main(argv) -> int, help)
COMMANDS: dict[str, tuple[Callable[[], Main], str]] = {
    "bench": (_bench, "micro-benchmarks printing JSON (mpc, tick, sim, perception)"),
    "study": (_study, "closed-loop precision studies printing JSON"),
    "sim": (_sim, "the PyBullet endpoint process and its scene control (reset, truth)"),
    "franka": (_franka, "the Franka robot endpoint (franky/libfranka)"),
    "camera": (_camera, "the camera endpoint (V4L2/UVC, RealSense, video file or image folder)"),
    "calibrate": (_calibrate, "camera intrinsics, camera in the table frame, table in the robot frame"),
    "router": (_router, "a Zenoh router in a Python session"),
    "serve": (_serve, "the control service (20 Hz loop, goals, model store)"),
    "up": (_up, "the whole stack as supervised children"),
    "demo": (_demo, "the embedded default: learn on X, track a circle with A"),
    "view": (_view, "a Foxglove live view: WebSocket server streaming the run channels (127.0.0.1:8765)"),
    "track": (_track, "submit a tracking goal and wait for its result"),
    "learn": (_learn, "learn models on the object in front of the robot and save them"),
    "status": (_status, "print the status of the running processes"),
    "cancel": (_cancel, "cancel one goal or all goals"),
    "models": (_models, "list, show or remove stored models"),
    "objects": (lambda: _objects, "object specs: add (onboard one: tag map entry, printable tag), random"),
}


def _usage() -> str:
    lines = ["usage: unopush <command> [options]   (unopush <command> --help for its options)", "", "commands:"]
    lines += [f"  {name:<8} {help_}" for name, (_, help_) in COMMANDS.items()]
    lines += ["", "Commands that join a robot's Zenoh network take -e/--connect, -l/--listen, -m/--mode,",
              "-c/--zenoh-config FILE.json5, --cfg KEY:VALUE and --prefix, and read UNOPUSH_CONNECT, UNOPUSH_PREFIX",
              "and ZENOH_CONFIG (command line > environment > config file > default; docs/client.md)."]
    return "\n".join(lines)


def _terminate_like_interrupt() -> None:
    """SIGTERM unwinds like Ctrl-C (``KeyboardInterrupt`` in the main thread), so ``with`` blocks and
    ``finally`` clauses run: a study or bench stops the stack it started instead of leaving its
    children behind; SIGINT interrupts even when inherited as ignored. Commands with their own handlers
    (serve, sim, up, ...) replace these."""
    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)
    # a shell without job control starts background commands (`cmd &`) with SIGINT ignored, and Python
    # keeps an inherited SIG_IGN: then `kill -INT` (what Ctrl-C sends) would not cancel a goal
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"unopush: unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    _terminate_like_interrupt()
    try:
        command_main = COMMANDS[name][0]()
        return int(command_main(rest) or 0)
    except ModuleNotFoundError as exc:
        hint = missing_extra(exc)
        if hint is None:
            raise
        print(f"unopush {name}: {hint}", file=sys.stderr)
        return EXIT_MISSING_EXTRA
    except KeyboardInterrupt:  # commands that run something cancel it themselves; none prints a traceback
        print(f"unopush {name}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
