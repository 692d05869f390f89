"""One real stack for every fuzz test (router in this process, sim and service processes), the two
fuzz profiles, and the checks every fuzz test ends with: both processes alive, nothing written
outside the runs and store folders."""

from __future__ import annotations

import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.service.stack import ServiceStack
from tests.support.processes import REPO

SLOW_EXAMPLES = 2000  # per key, under `pytest -m slow`
# "default" runs in `make test` (a handful of cases per key); "slow" is the long profile
PROFILES = [pytest.param("default", id="default"), pytest.param("slow", id="slow", marks=pytest.mark.slow)]
WRITABLE = ("models", "runs")  # the service's store and runs folders inside the stack's tmp dir


def fuzz(strategy: st.SearchStrategy, check: Callable[[object], None], profile: str, default_examples: int) -> None:
    """Run ``check`` on examples of ``strategy``: ``default_examples`` of them, or SLOW_EXAMPLES in the
    slow profile; derandomized so CI sees the same cases every time, no deadline (real processes)."""
    examples = SLOW_EXAMPLES if profile == "slow" else default_examples

    @settings(max_examples=examples, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                     HealthCheck.function_scoped_fixture])
    @given(strategy)
    def run(payload) -> None:
        check(payload)

    run()


def files_outside_writable(stack: ServiceStack) -> set[Path]:
    """Every file under the stack's tmp dir but outside its store and runs folders, the tmp dir's
    siblings (a ``..`` escape), and files in the repository that git does not know (the processes'
    working directory)."""
    found = {p for p in stack.tmp.rglob("*") if p.relative_to(stack.tmp).parts[0] not in WRITABLE}
    found |= set(stack.tmp.parent.iterdir())
    untracked = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=REPO,
                               capture_output=True, text=True, check=True).stdout
    found |= {REPO / line[3:] for line in untracked.splitlines() if line.startswith("??")}
    return found


@pytest.fixture(scope="package")
def stack(tmp_path_factory):
    s = ServiceStack(tmp_path_factory.mktemp("fuzz")).start()
    yield s
    s.stop()


@pytest.fixture
def guarded(stack):
    """The stack, checked after the test: no process died, no file appeared outside its folder."""
    before = files_outside_writable(stack)
    yield stack
    assert stack.sim.alive, f"the sim died:\n{stack.sim.output()[-3000:]}"
    assert stack.service.alive, f"the service died:\n{stack.service.output()[-3000:]}"
    assert files_outside_writable(stack) == before
