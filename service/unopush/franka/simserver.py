"""`python -m unopush.franka.simserver [--host 127.0.0.1]`: a franky-sim Franka (MuJoCo) serving the real
libfranka network protocol on a loopback address, for tests and dry runs of the Franka bridge.

Prints ``READY franky-sim <host>`` when it serves; SIGINT/SIGTERM stop it. Runs headless
(``MUJOCO_GL=egl`` is set when unset). Not a robot: it reports zero external force and never
triggers collision reflexes (see docs/franka.md)."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m unopush.franka.simserver", description=__doc__)
    ap.add_argument("--host", default="127.0.0.1", help="loopback address to bind (port 1337, libfranka's)")
    ap.add_argument("--realtime", type=float, default=1.0, help="speed factor of the 1 kHz loop (1.0: real time)")
    a = ap.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import franky_sim
        from franky_sim.mujoco_simulator import MujocoSimulator
    except ImportError as exc:
        print(f"franky-sim unavailable: {exc}", flush=True)
        return 3
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        with MujocoSimulator(enable_visualization=False) as sim:
            robot = sim.add_robot()
            with franky_sim.SimulationServer(sim, hostname_candidates=[a.host]) as server:
                server.run_async(realtime=a.realtime)
                print(f"READY franky-sim {robot.hostname}", flush=True)
                while not stop.wait(0.2):
                    if server.async_thread is not None and not server.async_thread.is_alive():
                        print("franky-sim: control loop died", flush=True)
                        return 1
    except Exception as exc:  # noqa: BLE001 - a failing simulator is reported as one line
        print(f"franky-sim failed: {type(exc).__name__}: {exc}", flush=True)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
