"""Real processes for integration tests, as context managers that wait until ready and clean up.

A child prints a line starting with ``READY`` on stdout when it serves; everything it prints is kept
so a failing test can show it. Children run in their own process group and are stopped with
SIGTERM (then SIGKILL) so nothing is left behind.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
# diagnosis: `UNOPUSH_TEST_ZENOH_LOG=warn,zenoh_transport=debug pytest` logs Zenoh in the test process
# (tests/conftest.py) and in the long-running children named here, but not in command-line children,
# whose stdout tests parse (Zenoh logs to stdout)
ZENOH_LOG = os.environ.pop("UNOPUSH_TEST_ZENOH_LOG", "")
ZENOH_LOGGED = ("service", "sim", "up", "uno-perception")


class ManagedProcess:
    def __init__(self, argv: list[str], *, name: str, ready_timeout_s: float = 60.0,
                 env: dict[str, str] | None = None, cwd: Path | None = None):
        self.argv = argv
        self.name = name
        self.ready_timeout_s = ready_timeout_s
        self.env = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
        if ZENOH_LOG and name in ZENOH_LOGGED:
            self.env["UNOPUSH_ZENOH_LOG"] = ZENOH_LOG
        self.cwd = cwd or REPO
        self.lines: deque[str] = deque(maxlen=2000)
        self.proc: subprocess.Popen[str] | None = None
        self._ready = threading.Event()

    def start(self) -> ManagedProcess:
        self.proc = subprocess.Popen(self.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     env=self.env, cwd=self.cwd, start_new_session=True)
        threading.Thread(target=self._pump, daemon=True).start()
        deadline = time.monotonic() + self.ready_timeout_s
        while not self._ready.wait(0.05):
            if self.proc.poll() is not None:
                raise RuntimeError(f"{self.name} exited with {self.proc.returncode} before READY:\n{self.output()}")
            if time.monotonic() > deadline:
                self.stop()
                raise TimeoutError(f"{self.name} not READY after {self.ready_timeout_s} s:\n{self.output()}")
        return self

    def _pump(self) -> None:
        assert self.proc is not None and self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))
            if line.startswith("READY"):
                self._ready.set()

    def output(self) -> str:
        return "\n".join(self.lines)

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def signal(self, sig: int) -> None:
        if self.alive:
            os.killpg(self.proc.pid, sig)

    def stop(self, timeout_s: float = 10.0) -> int | None:
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.signal(signal.SIGKILL)
                self.proc.wait(5)
        return self.proc.returncode

    def __enter__(self) -> ManagedProcess:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def unopush(*args: str, name: str, **kw) -> ManagedProcess:
    """The `unopush` console script of this venv with arguments."""
    return ManagedProcess([str(BIN / "unopush"), *args], name=name, **kw)
