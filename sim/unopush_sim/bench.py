"""`unopush bench sim [--json]`: physics real-time factor, one 640x480 render, one whole lockstep tick
(render + publish + ClockAck round trip + physics) through a real router in this process."""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import threading
import time
from dataclasses import replace

import numpy as np
from unopush.protocol import Clock, ClockAck, Keys, decode
from unopush.transport.session import ZenohConfig, free_tcp_port, open_router, open_session

from unopush_sim import spec as specs
from unopush_sim.config import SceneConfig, SimConfig
from unopush_sim.scene import Scene


def bench_physics(seconds: float = 5.0) -> float:
    sc = Scene(SceneConfig())
    try:
        sc.load_object(specs.load_builtin("X"), (0.0, 0.0, 0.0))
        n = int(seconds * sc.cfg.physics_hz)
        t = time.perf_counter()
        for k in range(n):
            x = -0.08 + 0.05 * k * sc.dt
            sc.set_tip_target(np.array([min(x, 0.1), 0.005, 0.02]))
            sc.step()
        return seconds / (time.perf_counter() - t)
    finally:
        sc.close()


def bench_render(n: int = 10) -> float:
    sc = Scene(SceneConfig())
    try:
        sc.load_object(specs.load_builtin("D"), (0.0, 0.0, 0.3))
        times = []
        for _ in range(n):
            t = time.perf_counter()
            sc.render(sc.cfg.camera)
            times.append((time.perf_counter() - t) * 1000)
        return statistics.median(times)
    finally:
        sc.close()


def bench_lockstep(ticks: int = 30) -> float:
    from unopush_sim.endpoint import SimEndpoint

    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    router = open_router(endpoint)
    keys = Keys("uno/bench")
    cfg = replace(SimConfig(), connect=endpoint, prefix=keys.prefix)
    ep = SimEndpoint(cfg, specs.load_builtin("X"))
    client = open_session(ZenohConfig(connect=endpoint))
    stamps: list[float] = []
    done = threading.Event()

    def on_clock(sample) -> None:
        c = decode(Clock, sample.payload.to_bytes())
        stamps.append(time.perf_counter())
        if len(stamps) > ticks:
            done.set()
        client.put(keys.clock_ack, ClockAck(tick=c.tick, client_id="bench").to_bytes())

    sub = client.declare_subscriber(keys.clock, on_clock)
    try:
        ep.start()
        done.wait(ticks * 2.0 + 10)
    finally:
        sub.undeclare()
        ep.stop()
        client.close()
        router.close()
    gaps = np.diff(stamps[2:]) * 1000  # skip the first ticks (start-up, lockstep timeout before subscribing)
    return float(np.median(gaps)) if len(gaps) else float("nan")


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="unopush bench sim")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    out = {"bench": "sim", "physics_rtf": round(bench_physics(), 2), "render_ms_p50": round(bench_render(), 2),
           "lockstep_tick_ms_p50": round(bench_lockstep(), 2)}
    if not a.json:
        print(f"physics {out['physics_rtf']}x real time, render {out['render_ms_p50']} ms, "
              f"lockstep tick {out['lockstep_tick_ms_p50']} ms (640x480, tick 0.05 s)")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
