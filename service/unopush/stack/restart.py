"""Restarting a crashed child of `unopush up` with back-off, up to a limit.

:class:`RestartPolicy` holds the numbers (typed, with units); :class:`RestartBudget` is the pure
decision for one child (how long to back off, or give up); :func:`supervise` is the loop of `up`
that watches the children, restarts the one that exited alone (same argv) and stops on a signal.
The other children keep running: every Zenoh client reconnects to a restarted router by itself.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from unopush.errors import UnoPushError

if TYPE_CHECKING:
    from unopush.stack.supervisor import Child, Stack

POLL_S = 0.5  # how often `up` looks at its children


@dataclass(frozen=True)
class RestartPolicy:
    """``max_restarts`` restarts of one child within ``window_s``; one more exit stops the stack.
    0 (the default of :class:`~unopush.stack.supervisor.StackConfig`): the first exit stops it."""

    max_restarts: int = 0
    window_s: float = 300.0          # s, the sliding window the restarts are counted in
    first_backoff_s: float = 1.0     # s, before the first restart; doubles with each further one
    max_backoff_s: float = 16.0      # s, the back-off never grows beyond this
    stable_after_s: float = 60.0     # s, a child up this long starts again at first_backoff_s

    def __post_init__(self) -> None:
        if self.max_restarts < 0:
            raise ValueError(f"max_restarts must be >= 0, got {self.max_restarts}")
        if not 0 < self.first_backoff_s <= self.max_backoff_s:
            raise ValueError("back-off must satisfy 0 < first_backoff_s <= max_backoff_s")


class RestartBudget:
    """The restart decisions for one child (pure: times are passed in, monotonic seconds)."""

    def __init__(self, policy: RestartPolicy):
        self.policy = policy
        self.restarts: deque[float] = deque()  # when each restart within the window was decided
        self._backoff_s = policy.first_backoff_s

    def on_exit(self, now_s: float, started_s: float) -> float | None:
        """The child started at ``started_s`` exited at ``now_s``: the back-off before its restart,
        or None when it has used up its restarts within the window."""
        p = self.policy
        if now_s - started_s >= p.stable_after_s:
            self._backoff_s = p.first_backoff_s
        while self.restarts and now_s - self.restarts[0] > p.window_s:
            self.restarts.popleft()
        if len(self.restarts) >= p.max_restarts:
            return None
        self.restarts.append(now_s)
        backoff = self._backoff_s
        self._backoff_s = min(self._backoff_s * 2.0, p.max_backoff_s)
        return backoff


def supervise(stack: Stack, stop: threading.Event, say: Callable[[str], None]) -> int:
    """Watch the children until ``stop`` is set (exit code 0) or a child exits past its budget (1).
    A signal that sets ``stop`` during a back-off or a restart ends the wait at once."""
    policy = stack.config.restart
    budgets: dict[str, RestartBudget] = {}
    started = {c.name: time.monotonic() for c in stack.children}
    while not stop.wait(POLL_S):
        for child in [c for c in stack.children if c.proc.poll() is not None]:
            code = child.proc.returncode
            budget = budgets.setdefault(child.name, RestartBudget(policy))
            backoff = budget.on_exit(time.monotonic(), started[child.name])
            if backoff is None:
                if policy.max_restarts == 0:
                    say(f"{child.name} exited with code {code}; stopping the stack")
                else:
                    say(f"{child.name} exited with code {code} and kept crashing ({policy.max_restarts} "
                        f"restarts within {policy.window_s:.0f} s); stopping the stack")
                return 1
            say(f"{child.name} exited with code {code}; restart {len(budget.restarts)} of "
                f"{policy.max_restarts} in {backoff:g} s")
            if stop.wait(backoff) or not _restart(stack, child, stop, say):
                return 0 if stop.is_set() else 1
            started[child.name] = time.monotonic()
    return 0


def _restart(stack: Stack, child: Child, stop: threading.Event, say: Callable[[str], None]) -> bool:
    """Start ``child`` again and wait for its READY. True: it serves, or it exited before READY (the
    watch loop counts that as its next exit); False: stopped meanwhile, or it never got ready."""
    fresh = stack.restart(child)
    try:
        if not fresh.wait_ready(stack.config.ready_timeout_s, stop):
            return False
    except UnoPushError as exc:
        if fresh.proc.poll() is not None:
            return True
        say(f"{child.name} could not be restarted: {exc}; stopping the stack")
        return False
    say(f"{child.name} restarted (pid {fresh.proc.pid})")
    return True
