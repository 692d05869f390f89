"""SIGTERM to a study (a command that starts its own stack) stops that stack: no children are left."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest

from tests.support.processes import BIN

pytestmark = pytest.mark.integration

STACK = ("router", "sim", "serve")  # the children `study sim` starts


def children_of(pid: int) -> list[str]:
    """Command lines of the processes whose parent is ``pid`` (from /proc)."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            if ppid == pid:
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    found.append(f.read().replace(b"\0", b" ").decode())
        except (OSError, ValueError, IndexError):
            continue  # gone meanwhile
    return found


def signal_once_up(argv: list[str], stacks: int) -> tuple[subprocess.Popen, set[str], str, float]:
    """Start ``unopush ARGV``, wait until its ``stacks`` stacks run, SIGTERM it: (process, its children
    then, its stderr, seconds from the signal to its exit)."""
    proc = subprocess.Popen([str(BIN / "unopush"), *argv], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 90.0
        while sum(any(f" {c} " in cmd for c in STACK) for cmd in children_of(proc.pid)) < stacks * len(STACK):
            assert proc.poll() is None and time.monotonic() < deadline, "the study never started its stacks"
            time.sleep(0.2)
        children = set(children_of(proc.pid))
        sent = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
        return proc, children, err, time.monotonic() - sent
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


def test_sigterm_to_a_study_stops_the_stack_it_started(tmp_path):
    proc, children, err, _ = signal_once_up(["study", "sim", "--objects", "A", "--settings", "1",
                                             "--store", str(tmp_path / "models"), "--runs", str(tmp_path / "runs")], 1)
    assert proc.returncode != 0 and "Traceback" not in err, err
    left = [cmd for cmd in children if cmd_alive(cmd)]
    assert not left, left


def cmd_alive(cmdline: str) -> bool:
    """A process with exactly this command line still runs."""
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    if f.read().replace(b"\0", b" ").decode() == cmdline:
                        return True
            except OSError:
                continue
    return False


def test_sigterm_to_a_parallel_study_stops_every_stack_at_once(tmp_path):
    """The cells of a named study run on worker threads: the signal stops their stacks, it does not wait
    for their goals (before, the study ran on until every cell was done)."""
    proc, children, err, took_s = signal_once_up(["study", "generalise", "--objects", "A", "--seeds", "0,1",
                                                  "--jobs", "2", "--out", str(tmp_path / "out")], 2)
    assert proc.returncode != 0 and "Traceback" not in err, err
    assert took_s < 30.0, f"the study took {took_s:.1f} s to stop"
    left = [cmd for cmd in children if cmd_alive(cmd)]
    assert not left, left
