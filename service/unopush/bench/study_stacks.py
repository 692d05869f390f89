"""The lockstep stacks a named study's workers run, so that Ctrl-C or SIGTERM stops them all at once.

``run_study`` runs its cells on worker threads (``--jobs N`` stacks at once, one worker for ``--jobs 1``).
Ctrl-C reaches the main thread only: without this registry the pool waited for every worker to finish
its cells, so an interrupted study kept running for as long as its goals took. Now the main thread
stops every registered stack; the goal in flight then fails at once (the service's liveliness token is
gone), each worker finds ``LIVE.stopped`` set before its next cell, and the pool drains in seconds.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

from unopush.errors import UnoPushError
from unopush.stack.supervisor import Stack, StackConfig

# a stack stopped by an interrupt: its children get this long after SIGTERM before SIGKILL (s)
INTERRUPT_GRACE_S = 5.0


class StudyInterrupted(UnoPushError):
    """The study was interrupted (Ctrl-C or SIGTERM): no further cell starts."""


class LiveStacks:
    """The stacks running now (thread-safe); ``stop_all`` stops them and every later ``add``."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._stacks: list[Stack] = []
        self.stopped = threading.Event()

    def reset(self) -> None:
        """A new study begins (one process may run several, e.g. tests)."""
        self.stopped.clear()

    def add(self, stack: Stack) -> None:
        with self._lock:
            self.check()
            self._stacks.append(stack)

    def discard(self, stack: Stack) -> None:
        with self._lock:
            if stack in self._stacks:
                self._stacks.remove(stack)

    def check(self) -> None:
        """Raise ``StudyInterrupted`` once the study was interrupted (called before each cell)."""
        if self.stopped.is_set():
            raise StudyInterrupted("the study was interrupted")

    def stop_all(self) -> None:
        self.stopped.set()
        with self._lock:
            stacks = list(self._stacks)
        for stack in stacks:
            stack.stop(grace_s=INTERRUPT_GRACE_S)


LIVE = LiveStacks()


@contextmanager
def study_stack(config: StackConfig, echo: bool) -> Iterator[Stack]:
    """A started ``Stack`` registered in ``LIVE`` while the block runs, stopped after it."""
    with Stack(config, echo=echo) as stack:
        LIVE.add(stack)
        try:
            yield stack
        finally:
            LIVE.discard(stack)
