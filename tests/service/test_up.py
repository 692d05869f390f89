"""`unopush up` starts the whole stack as supervised children and Ctrl-C (SIGINT) stops all of them,
leaving no process behind."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
import uuid

import pytest
from unopush.transport.aio import get_blocking
from unopush.transport.session import ZenohConfig, free_tcp_port, open_session

from tests.support.processes import BIN, ManagedProcess

pytestmark = pytest.mark.integration


def children_of(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-e", "-o", "pid=,ppid="], capture_output=True, text=True).stdout
    pairs = [tuple(map(int, line.split())) for line in out.splitlines() if line.strip()]
    found, frontier = [], [pid]
    while frontier:
        parent = frontier.pop()
        kids = [p for p, pp in pairs if pp == parent]
        found += kids
        frontier += kids
    return found


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def start_up(tmp_path) -> tuple[ManagedProcess, str, str]:
    """`unopush up --truth-as-pose` on a free port and its own prefix, once it is READY."""
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    prefix = f"uno/up{uuid.uuid4().hex[:6]}"
    up = ManagedProcess([str(BIN / "unopush"), "up", "--listen", endpoint, "--prefix", prefix, "--truth-as-pose",
                         "--store", str(tmp_path / "models"), "--runs", str(tmp_path / "runs")],
                        name="up", ready_timeout_s=120).start()
    return up, endpoint, prefix


def assert_sigint_leaves_nothing(up: ManagedProcess, descendants: list[int]) -> None:
    """SIGINT to `up` exits 0 and, within 10 s, none of ``descendants`` is left."""
    os.kill(up.proc.pid, signal.SIGINT)
    assert up.proc.wait(30) == 0, up.output()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(alive(p) for p in descendants):
        time.sleep(0.2)
    assert not [p for p in descendants if alive(p)], up.output()


def test_up_serves_and_sigint_leaves_nothing_behind(tmp_path):
    up, endpoint, prefix = start_up(tmp_path)
    try:
        descendants = children_of(up.proc.pid)
        assert len(descendants) >= 3, descendants  # router, sim, service (and their own helpers)
        session = open_session(ZenohConfig(connect=endpoint))
        try:
            replies = [json.loads(r) for r in get_blocking(session, f"{prefix}/status/*", timeout_s=3.0)]
        finally:
            session.close()
        assert {"service", "endpoint"} <= {r["component"] for r in replies}
        assert_sigint_leaves_nothing(up, descendants)
    finally:
        up.stop()


def _status(session, prefix: str, component: str) -> dict | None:
    replies = [json.loads(r) for r in get_blocking(session, f"{prefix}/status/{component}", timeout_s=2.0)]
    return replies[0] if replies else None


def test_up_restarts_a_killed_sim_and_the_stack_serves_again(tmp_path):
    up, endpoint, prefix = start_up(tmp_path)
    try:
        session = open_session(ZenohConfig(connect=endpoint))
        try:
            old_sim = _status(session, prefix, "endpoint")["pid"]
            os.kill(old_sim, signal.SIGKILL)
            deadline, answer = time.monotonic() + 45, None
            while time.monotonic() < deadline and not (answer and answer["pid"] != old_sim):
                time.sleep(0.5)
                answer = _status(session, prefix, "endpoint")
            assert answer and answer["pid"] != old_sim, up.output()
            assert _status(session, prefix, "service") is not None, up.output()
        finally:
            session.close()
        restarted = f"sim restarted (pid {answer['pid']})"  # the new sim may serve before `up` reads its READY
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and restarted not in up.output():
            time.sleep(0.2)
        assert up.alive, up.output()
        log = up.output()
        assert "sim exited with code -9; restart 1 of 5 in 1 s" in log, log
        assert restarted in log, log
        descendants = children_of(up.proc.pid)
        assert_sigint_leaves_nothing(up, descendants)
    finally:
        up.stop()
