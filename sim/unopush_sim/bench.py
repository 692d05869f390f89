"""`unopush bench sim [--json] [--renderer auto|egl|tiny] [--camera-width W --camera-height H]`: physics
real-time factor, one render (the sim's camera, 800x600 by default), one whole lockstep tick (render +
publish + ClockAck round trip + physics) through a real router in this process, and the same tick when
the client acks only once the C++ sidecar's pose of the tick's frame has arrived (as a perception study
does; needs `make cpp`). Rendering and ticks are measured for the chosen renderer and, side by side in
the same run, for the TinyRenderer."""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from unopush.bench.perception import BINARY, REPO
from unopush.protocol import Clock, ClockAck, Keys, ObjectPose, decode
from unopush.transport.session import ZenohConfig, free_tcp_port, open_router, open_session

from unopush_sim import spec as specs
from unopush_sim.config import RENDERER_CHOICES, SceneConfig, SimConfig
from unopush_sim.scene import Scene

POSE_WAIT_S = 2.0        # wall: ack a tick without its pose after this (no detection: the tick shows it)
SIDECAR_READY_S = 30.0


def bench_physics(seconds: float = 5.0) -> float:
    sc = Scene(replace(SceneConfig(), renderer="tiny"))  # no camera here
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


def scene_config(renderer: str, size: tuple[int, int] | None = None) -> SceneConfig:
    """The default scene with ``renderer`` and, if given, the camera's (width, height) in px."""
    cfg = replace(SceneConfig(), renderer=renderer)
    return cfg if size is None else replace(cfg, camera=replace(cfg.camera, width=size[0], height=size[1]))


def bench_render(renderer: str = "auto", n: int = 10, size: tuple[int, int] | None = None) -> tuple[str, float]:
    """The renderer ``renderer`` resolved to and its median render time (ms)."""
    sc = Scene(scene_config(renderer, size))
    try:
        sc.load_object(specs.load_builtin("D"), (0.0, 0.0, 0.3))
        sc.render(sc.cfg.camera)  # the first frame uploads meshes and textures
        times = []
        for _ in range(n):
            t = time.perf_counter()
            sc.render(sc.cfg.camera)
            times.append((time.perf_counter() - t) * 1000)
        return sc.renderer.name, statistics.median(times)
    finally:
        sc.close()


class _Acker:
    """Acks every Clock tick: at once, or (``wait_pose``) once the ObjectPose stamped with the tick's sim
    time has arrived, at most POSE_WAIT_S later. Keeps the wall time of every Clock."""

    def __init__(self, session, keys: Keys, ticks: int, wait_pose: bool):
        self.session, self.keys, self.ticks, self.wait_pose = session, keys, ticks, wait_pose
        self.stamps: list[float] = []
        self.done = threading.Event()
        self._cond = threading.Condition()
        self._clocks: list[Clock] = []
        self._pose_stamps: set[float] = set()
        self._subs = [session.declare_subscriber(keys.clock, self._on_clock)]
        if wait_pose:
            self._subs.append(session.declare_subscriber(keys.object_pose, self._on_pose))
        self._worker = threading.Thread(target=self._run, name="bench-acker", daemon=True)
        self._worker.start()

    def _on_clock(self, sample) -> None:
        c = decode(Clock, sample.payload.to_bytes())
        with self._cond:
            self.stamps.append(time.perf_counter())
            if len(self.stamps) > self.ticks:
                self.done.set()
            self._clocks.append(c)
            self._cond.notify_all()

    def _on_pose(self, sample) -> None:
        m = decode(ObjectPose, sample.payload.to_bytes())
        with self._cond:
            self._pose_stamps.add(round(m.stamp_s, 6))
            self._cond.notify_all()

    def _run(self) -> None:
        while not self.done.is_set():
            with self._cond:
                if not self._cond.wait_for(lambda: self._clocks or self.done.is_set(), 0.5) or self.done.is_set():
                    continue
                c = self._clocks.pop(0)
                stamp = round(c.sim_time_s, 6)
                if self.wait_pose:
                    self._cond.wait_for(lambda stamp=stamp: stamp in self._pose_stamps, POSE_WAIT_S)
            self.session.put(self.keys.clock_ack, ClockAck(tick=c.tick, client_id="bench").to_bytes())

    def close(self) -> None:
        self.done.set()
        self._worker.join(5)
        for s in self._subs:
            s.undeclare()


def _start_sidecar(endpoint: str, keys: Keys, log: Path) -> subprocess.Popen:
    out = log.open("w")
    proc = subprocess.Popen([str(BINARY), "--connect", endpoint, "--prefix", keys.prefix, "--camera", "top",
                             "--tags", str(REPO / "deploy" / "tags.json")], stdout=out, stderr=subprocess.STDOUT,
                            start_new_session=True)
    deadline = time.monotonic() + SIDECAR_READY_S
    while "READY" not in log.read_text():
        if proc.poll() is not None or time.monotonic() > deadline:
            _stop_sidecar(proc)
            raise RuntimeError(f"uno-perception did not start:\n{log.read_text()}")
        time.sleep(0.05)
    return proc


def _stop_sidecar(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def bench_lockstep(renderer: str = "auto", ticks: int = 30, perception: bool = False,
                   size: tuple[int, int] | None = None) -> float:
    """Median wall time between two Clock ticks (ms); with ``perception`` the sidecar runs and each
    tick is acked only after its pose."""
    from unopush_sim.endpoint import SimEndpoint

    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    router = open_router(endpoint)
    keys = Keys("uno/bench")
    cfg = replace(SimConfig(), connect=endpoint, prefix=keys.prefix, scene=scene_config(renderer, size))
    client = open_session(ZenohConfig(connect=endpoint))
    acker = _Acker(client, keys, ticks + (10 if perception else 0), wait_pose=perception)
    sidecar = None
    ep = None
    try:
        with tempfile.TemporaryDirectory(prefix="unopush_bench_") as tmp:
            sidecar = _start_sidecar(endpoint, keys, Path(tmp) / "sidecar.log") if perception else None
            ep = SimEndpoint(cfg, specs.load_builtin("X"))
            ep.start()
            acker.done.wait(acker.ticks * (POSE_WAIT_S + 2.0) + 10)
    finally:
        acker.close()
        if ep is not None:
            ep.stop()
        if sidecar is not None:
            _stop_sidecar(sidecar)
        client.close()
        router.close()
    # skip the first ticks (start-up, lockstep timeout before subscribing, camera info before the first pose)
    gaps = np.diff(acker.stamps[12 if perception else 2:]) * 1000
    return float(np.median(gaps)) if len(gaps) else float("nan")


def bench_renderer(renderer: str, size: tuple[int, int] | None = None) -> dict:
    name, render_ms = bench_render(renderer, size=size)
    out = {"renderer": name, "render_ms_p50": round(render_ms, 2),
           "lockstep_tick_ms_p50": round(bench_lockstep(name, size=size), 2)}
    if BINARY.exists():
        out["lockstep_tick_perception_ms_p50"] = round(bench_lockstep(name, perception=True, size=size), 2)
    return out


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="unopush bench sim")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--renderer", choices=RENDERER_CHOICES, default="auto",
                    help="the renderer measured (the TinyRenderer is measured beside it)")
    ap.add_argument("--camera-width", type=int, help="frame width in px (default: the sim's camera)")
    ap.add_argument("--camera-height", type=int, help="frame height in px (default: the sim's camera)")
    a = ap.parse_args(argv)
    cam = SceneConfig().camera
    size = (a.camera_width or cam.width, a.camera_height or cam.height)
    chosen = bench_renderer(a.renderer, size)
    runs = [chosen] if chosen["renderer"] == "tiny" else [chosen, bench_renderer("tiny", size)]
    out = {"bench": "sim", "physics_rtf": round(bench_physics(), 2), "camera": list(size), **chosen,
           "renderers": {r["renderer"]: {k: v for k, v in r.items() if k != "renderer"} for r in runs}}
    if not a.json:
        print(f"physics {out['physics_rtf']}x real time (tick 0.05 s), camera {size[0]}x{size[1]}")
        for r in runs:
            extra = r.get("lockstep_tick_perception_ms_p50", math.nan)
            print(f"{r['renderer']}: render {r['render_ms_p50']} ms, lockstep tick {r['lockstep_tick_ms_p50']} ms, "
                  f"with perception {extra} ms")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
