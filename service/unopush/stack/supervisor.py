"""Start the whole stack as supervised children with prefixed logs; stop them all, leaving nothing.

The endpoint is the PyBullet sim, or with ``franka_host`` the Franka bridge (then the service runs in
wall-clock mode and poses come from the perception sidecar fed by a real camera endpoint).

Each child runs in its own process group and prints ``READY ...`` when it serves; the supervisor
starts them in dependency order (router → endpoint → perception → service), waits for each, and on
stop sends SIGTERM to every group in reverse order (SIGKILL after a grace period). With a
``RestartPolicy`` that allows restarts, `unopush up` restarts a crashed child alone
(:mod:`unopush.stack.restart`); by default nothing is restarted.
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
from unopush.paths import default_runs_dir, default_store_dir, user_path
from unopush.stack.restart import RestartPolicy
from unopush.stack.sidecar import find_perception_binary, missing_binary_message
from unopush.tagmap import default_tag_map_path
from unopush.transport.session import free_tcp_port

UNOPUSH = [sys.executable, "-m", "unopush.cli"]


@dataclass
class StackConfig:
    listen: str | None = None            # router endpoint; None: a free loopback port
    prefix: str = "uno/panda"
    lockstep: bool = True
    object: str = "X"                    # built-in name or a spec file
    perception: bool | None = None       # None: in the sim, use the sidecar when it is found; on hardware: required
    perception_binary: Path | None = None  # None: $UNOPUSH_PERCEPTION_BIN, PATH, a source checkout's build/
    tags_file: Path | None = None        # the sidecar's tag map; None: the user's map, else the shipped one
    camera: bool = True
    store_dir: Path = field(default_factory=default_store_dir)
    runs_dir: Path = field(default_factory=default_runs_dir)
    extra_sim_args: list[str] = field(default_factory=list)
    franka_host: str | None = None       # set: the Franka bridge instead of the sim, service in wall-clock mode
    franka_config: Path | None = None    # FrankaConfig JSON (docs/franka.md)
    service_config: Path | None = None   # ServiceConfig JSON for `unopush serve --config` (docs/service.md)
    ready_timeout_s: float = 90.0
    restart: RestartPolicy = field(default_factory=RestartPolicy)  # default: no restarts (a crash is final)


class Child:
    def __init__(self, name: str, argv: list[str], echo: bool):
        self.name = name
        self.argv = argv
        self.echo = echo
        self.ready = threading.Event()
        self.lines: list[str] = []
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        # children run in the caller's working directory: every path they get is absolute anyway
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True, env=env)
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

    def wait_ready(self, timeout_s: float, stop: threading.Event | None = None) -> bool:
        """True once the child printed READY; False as soon as ``stop`` is set (a signal to `up`)."""
        deadline = time.monotonic() + timeout_s
        while not self.ready.wait(0.1):
            if stop is not None and stop.is_set():
                return False
            if self.proc.poll() is not None:
                tail = "\n".join(self.lines[-30:])
                raise UnoPushError(f"{self.name} exited with code {self.proc.returncode}:\n{tail}")
            if time.monotonic() > deadline:
                raise UnoPushError(f"{self.name} not ready after {timeout_s:.0f} s")
        return True

    def terminate(self) -> None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.kill_group()

    def kill_group(self) -> None:
        """SIGKILL the child's process group even after the child itself is gone: helpers it
        started are left in the group when it crashes."""
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


class Stack:
    def __init__(self, config: StackConfig, echo: bool = True):
        self.config = config
        self.echo = echo
        self.endpoint = config.listen or f"tcp/127.0.0.1:{free_tcp_port()}"
        self.children: list[Child] = []
        self.perception_binary = find_perception_binary(config.perception_binary)

    @property
    def uses_perception(self) -> bool:
        """Whether the sidecar runs. On hardware it is required unless switched off explicitly: poses come
        only from it, so a missing binary is an error in start(), never a silent run without poses."""
        c = self.config
        if c.perception is None:
            return c.franka_host is not None or (self.perception_binary is not None and c.camera)
        return c.perception

    def _start(self, name: str, argv: list[str]) -> Child:
        child = Child(name, argv, self.echo)
        self.children.append(child)
        child.wait_ready(self.config.ready_timeout_s)
        return child

    def start(self) -> Stack:
        c = self.config
        common = ["--connect", self.endpoint, "--prefix", c.prefix]
        if self.uses_perception and self.perception_binary is None:
            raise UnoPushError(missing_binary_message())
        try:
            self._start("router", [*UNOPUSH, "router", "--listen", self.endpoint])
            if c.franka_host is not None:
                self._start_franka(common)
            else:
                self._start_sim(common)
            if self.uses_perception:
                tags = user_path(c.tags_file) if c.tags_file else default_tag_map_path()
                self._start("perception", [str(self.perception_binary), *common, "--tags", str(tags)])
            serve = [*UNOPUSH, "serve", *common, "--store", str(user_path(c.store_dir)),
                     "--runs", str(user_path(c.runs_dir))]
            if c.lockstep and c.franka_host is None:
                serve.append("--lockstep")
            if c.service_config is not None:
                serve += ["--service-config", str(user_path(c.service_config))]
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
            argv += ["--franka-config", str(user_path(c.franka_config))]
        self._start("franka", argv)

    def _start_sim(self, common: list[str]) -> None:
        c = self.config
        obj = ["--object-spec", str(user_path(c.object))] if c.object.endswith(".json") else ["--object", c.object]
        sim = [*UNOPUSH, "sim", *common, "--lockstep" if c.lockstep else "--realtime", *obj]
        if not self.uses_perception:
            sim.append("--truth-as-pose")
        if not c.camera:
            sim.append("--no-camera")
        self._start("sim", sim + c.extra_sim_args)

    def restart(self, old: Child) -> Child:
        """Start a crashed child again with the same argv, in its place (the stop order stays the
        dependency order); does not wait for its READY."""
        old.kill_group()
        fresh = Child(old.name, old.argv, self.echo)
        self.children[self.children.index(old)] = fresh
        return fresh

    def child(self, name: str) -> Child:
        return next(c for c in self.children if c.name == name)

    def stop(self, grace_s: float = 10.0) -> None:
        """SIGTERM each child in reverse start order and wait for it (SIGKILL after ``grace_s``). A
        second signal during the wait (Ctrl-C twice, SIGTERM then SIGINT) ends the graceful part but
        still SIGKILLs every child's group: a study stopped that way left its router running."""
        try:
            for child in reversed(self.children):
                child.terminate()
                try:
                    child.proc.wait(grace_s)
                except subprocess.TimeoutExpired:
                    child.kill()
                    child.proc.wait(5)
        finally:
            for child in self.children:
                child.kill()
            self.children.clear()

    def __enter__(self) -> Stack:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
