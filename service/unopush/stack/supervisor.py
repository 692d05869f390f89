"""Start the whole stack as supervised children with prefixed logs; stop them all, leaving nothing.

The endpoint is the PyBullet sim, or with ``franka_host`` the Franka bridge (then the service runs in
wall-clock mode and poses come from the perception sidecar fed by a real camera endpoint).

Each child runs in its own process group and prints ``READY ...`` when it serves; the supervisor
starts them in dependency order (router → endpoint → perception → service), waits for each, and on
stop sends SIGTERM to every group in reverse order (SIGKILL after a grace period).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from unopush.errors import UnoPushError
from unopush.transport.session import free_tcp_port

REPO = Path(__file__).resolve().parents[3]
PERCEPTION_BINARY = REPO / "build" / "perception_cpp" / "uno-perception"
TAGS_FILE = REPO / "deploy" / "tags.json"
UNOPUSH = [sys.executable, "-m", "unopush.cli"]


@dataclass
class StackConfig:
    listen: str | None = None            # router endpoint; None: a free loopback port
    prefix: str = "uno/panda"
    lockstep: bool = True
    object: str = "X"                    # built-in name or a spec file
    perception: bool | None = None       # None: use the sidecar when it is built
    camera: bool = True
    store_dir: Path = Path("models")
    runs_dir: Path = Path("runs")
    extra_sim_args: list[str] = field(default_factory=list)
    franka_host: str | None = None       # set: the Franka bridge instead of the sim, service in wall-clock mode
    franka_config: Path | None = None    # FrankaConfig JSON (docs/franka.md)
    service_config: Path | None = None   # ServiceConfig JSON for `unopush serve --config` (docs/service.md)
    ready_timeout_s: float = 90.0


class Child:
    def __init__(self, name: str, argv: list[str], echo: bool):
        self.name = name
        self.argv = argv
        self.echo = echo
        self.ready = threading.Event()
        self.lines: list[str] = []
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True, env=env, cwd=REPO)
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            if len(self.lines) > 5000:
                del self.lines[:1000]
            if line.startswith("READY"):
                self.ready.set()
            if self.echo:
                sys.stderr.write(f"[{self.name:<10}] {line}\n")

    def wait_ready(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not self.ready.wait(0.1):
            if self.proc.poll() is not None:
                tail = "\n".join(self.lines[-30:])
                raise UnoPushError(f"{self.name} exited with code {self.proc.returncode}:\n{tail}")
            if time.monotonic() > deadline:
                raise UnoPushError(f"{self.name} not ready after {timeout_s:.0f} s")

    def terminate(self) -> None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass

    def kill(self) -> None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


class Stack:
    def __init__(self, config: StackConfig, echo: bool = True):
        self.config = config
        self.echo = echo
        self.endpoint = config.listen or f"tcp/127.0.0.1:{free_tcp_port()}"
        self.children: list[Child] = []

    @property
    def uses_perception(self) -> bool:
        c = self.config
        if c.perception is None:
            return PERCEPTION_BINARY.exists() and (c.camera or c.franka_host is not None)
        return c.perception

    def _start(self, name: str, argv: list[str]) -> Child:
        child = Child(name, argv, self.echo)
        self.children.append(child)
        child.wait_ready(self.config.ready_timeout_s)
        return child

    def start(self) -> Stack:
        c = self.config
        common = ["--connect", self.endpoint, "--prefix", c.prefix]
        try:
            self._start("router", [*UNOPUSH, "router", "--listen", self.endpoint])
            if c.franka_host is not None:
                self._start_franka(common)
            else:
                self._start_sim(common)
            if self.uses_perception:
                if not PERCEPTION_BINARY.exists():
                    raise UnoPushError(f"perception sidecar not built: {PERCEPTION_BINARY} (run make cpp)")
                self._start("perception", [str(PERCEPTION_BINARY), *common, "--tags", str(TAGS_FILE)])
            serve = [*UNOPUSH, "serve", *common, "--store", str(c.store_dir), "--runs", str(c.runs_dir)]
            if c.lockstep and c.franka_host is None:
                serve.append("--lockstep")
            if c.service_config is not None:
                serve += ["--service-config", str(c.service_config)]
            self._start("service", serve)
        except BaseException:
            self.stop()
            raise
        return self

    def _start_franka(self, common: list[str]) -> None:
        """The real robot: the Franka bridge. Object poses must come from perception fed by a camera
        endpoint publishing camera/<cam>/image and camera/<cam>/info (docs/protocol.md), not started here."""
        c = self.config
        argv = [*UNOPUSH, "franka", "--host", str(c.franka_host), *common]
        if c.franka_config is not None:
            argv += ["--franka-config", str(c.franka_config)]
        self._start("franka", argv)

    def _start_sim(self, common: list[str]) -> None:
        c = self.config
        obj = ["--object-spec", c.object] if c.object.endswith(".json") else ["--object", c.object]
        sim = [*UNOPUSH, "sim", *common, "--lockstep" if c.lockstep else "--realtime", *obj]
        if not self.uses_perception:
            sim.append("--truth-as-pose")
        if not c.camera:
            sim.append("--no-camera")
        self._start("sim", sim + c.extra_sim_args)

    def child(self, name: str) -> Child:
        return next(c for c in self.children if c.name == name)

    def stop(self, grace_s: float = 10.0) -> None:
        for child in reversed(self.children):
            child.terminate()
            try:
                child.proc.wait(grace_s)
            except subprocess.TimeoutExpired:
                child.kill()
                child.proc.wait(5)
        self.children.clear()

    def __enter__(self) -> Stack:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
