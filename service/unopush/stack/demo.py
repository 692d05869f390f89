"""`unopush demo` (what `make demo` runs): the embedded default, end to end.

Starts router, lockstep sim with object X, the perception sidecar (when built) and the service;
learns ``cylinder-x`` from 10 random pushes on X; resets the scene to object A; tracks the 0.15 m
circle with the transferred model and online update; prints the result and where the plot is;
stops everything.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from unopush.errors import UnoPushError
from unopush.stack.supervisor import UNOPUSH, Stack, StackConfig

# where object A is put for tracking: the anchored circle (centre 0.15 m to its left) then lies
# near the middle of the sim's workspace (the polygon of the arm's reach, x from -0.22 to 0.25 m near y = 0)
TRACK_START_POSE = ("-0.02", "-0.15", "0.0")


def wait_for_pose(endpoint: str, prefix: str, object_name: str | None = None, timeout_s: float = 60.0) -> bool:
    """Until the service reports an object pose (of ``object_name`` if given): perception needs
    camera info and a few consistent frames after the scene changes."""
    from unopush.protocol import Keys
    from unopush.transport.aio import get_blocking
    from unopush.transport.session import ZenohConfig, open_session

    session = open_session(ZenohConfig(connect=endpoint))
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for raw in get_blocking(session, Keys(prefix).status("service"), timeout_s=2.0):
                pose = json.loads(raw).get("detail", {}).get("pose")
                if pose and (object_name is None or pose.get("object") == object_name):
                    return True
            time.sleep(0.5)
        return False
    finally:
        session.close()


def _run(argv: list[str], timeout_s: float) -> tuple[int, str]:
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=timeout_s)
    sys.stderr.write(proc.stderr[-2000:] if proc.returncode else "")
    return proc.returncode, proc.stdout


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="unopush demo", description=__doc__)
    p.add_argument("--pushes", type=int, default=10)
    p.add_argument("--object", default="A", help="object to track with the transferred model")
    p.add_argument("--truth-as-pose", action="store_true", help="skip perception, use the sim's true poses")
    p.add_argument("--quiet", action="store_true", help="do not echo the children's logs")
    args = p.parse_args(argv)
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    config = StackConfig(lockstep=True, object="X", perception=False if args.truth_as_pose else None)
    stack = Stack(config, echo=not args.quiet)
    t0 = time.monotonic()
    try:
        stack.start()
        common = ["--connect", stack.endpoint, "--prefix", config.prefix]
        print(f"demo: stack up on {stack.endpoint} (perception: {stack.uses_perception})", flush=True)
        if not wait_for_pose(stack.endpoint, config.prefix):
            print("demo: the service never received an object pose", flush=True)
            return 1
        print(f"demo: learning cylinder-x from {args.pushes} pushes on X ...", flush=True)
        code, out = _run([*UNOPUSH, "learn", *common, "--pushes", str(args.pushes), "--save", "cylinder-x",
                          "--json"], 1800)
        if code != 0:
            print(f"demo: learning failed: {out.strip()}", flush=True)
            return 1
        print(f"demo: {out.strip().splitlines()[-1]}", flush=True)
        code, out = _run([*UNOPUSH, "sim", "reset", *common, "--object", args.object,
                          "--pose", *TRACK_START_POSE], 60)
        if code != 0:
            print(f"demo: reset failed: {out.strip()}", flush=True)
            return 1
        if not wait_for_pose(stack.endpoint, config.prefix, args.object):
            print(f"demo: no pose of object {args.object} after the reset", flush=True)
            return 1
        time.sleep(2.0)  # a few more frames: the object has settled and its pose is steady
        print(f"demo: tracking the 0.15 m circle with object {args.object}, model cylinder-x, online update",
              flush=True)
        code, out = _run([*UNOPUSH, "track", "circle", *common, "--radius", "0.15", "--model", "cylinder-x",
                          "--json"], 1800)
        if not out.strip():
            print(f"demo: tracking gave no result (exit code {code})", flush=True)
            return 1
        last = out.strip().splitlines()[-1]
        result = json.loads(last)
        print(f"demo: result {last}", flush=True)
        if result.get("record"):
            print(f"demo: plot at {Path(result['record']) / 'path.png'}", flush=True)
        print(f"demo: done in {time.monotonic() - t0:.0f} s", flush=True)
        return 0 if result.get("status") == "succeeded" else 1
    except (UnoPushError, KeyboardInterrupt) as exc:
        print(f"demo: {exc or 'interrupted'}", flush=True)
        return 1
    finally:
        stack.stop()
