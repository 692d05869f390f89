"""The restart decisions of `unopush up` (pure): back-off doubling to its cap, the limit within the
window, the reset after a stable run, and no restarts at all by default."""

from __future__ import annotations

import sys
import threading

import pytest
from unopush.stack.restart import RestartBudget, RestartPolicy, supervise
from unopush.stack.supervisor import Child, Stack, StackConfig

POLICY = RestartPolicy(max_restarts=5, window_s=300.0, first_backoff_s=1.0, max_backoff_s=16.0, stable_after_s=60.0)


def test_backoff_doubles_up_to_its_cap_then_the_limit_stops_it():
    budget = RestartBudget(POLICY)
    now, backoffs = 0.0, []
    for _ in range(5):
        backoffs.append(budget.on_exit(now_s=now + 2.0, started_s=now))  # crashes 2 s after each start
        now += 2.0 + backoffs[-1]
    assert backoffs == [1.0, 2.0, 4.0, 8.0, 16.0]
    assert budget.on_exit(now_s=now + 2.0, started_s=now) is None  # the 6th exit within 5 minutes


def test_the_cap_holds_when_restarts_leave_the_window():
    budget = RestartBudget(RestartPolicy(max_restarts=2, window_s=10.0, stable_after_s=1e9))
    assert budget.on_exit(now_s=0.0, started_s=0.0) == 1.0
    assert budget.on_exit(now_s=5.0, started_s=4.0) == 2.0
    assert budget.on_exit(now_s=8.0, started_s=7.0) is None       # 2 restarts within 10 s: used up
    assert budget.on_exit(now_s=20.0, started_s=19.0) == 4.0      # both restarts are older than 10 s


def test_a_child_that_stayed_up_starts_again_at_the_first_backoff():
    budget = RestartBudget(POLICY)
    assert [budget.on_exit(now_s=t, started_s=t - 1.0) for t in (1.0, 3.0, 7.0)] == [1.0, 2.0, 4.0]
    assert budget.on_exit(now_s=200.0, started_s=130.0) == 1.0  # 70 s up >= 60 s: stable
    assert budget.on_exit(now_s=202.0, started_s=201.0) == 2.0


def test_the_stack_restarts_nothing_unless_asked():
    assert StackConfig().restart.max_restarts == 0
    assert RestartBudget(StackConfig().restart).on_exit(now_s=10.0, started_s=0.0) is None


def test_a_policy_with_impossible_numbers_is_refused():
    with pytest.raises(ValueError):
        RestartPolicy(max_restarts=-1)
    with pytest.raises(ValueError):
        RestartPolicy(first_backoff_s=4.0, max_backoff_s=2.0)


def test_a_child_that_keeps_crashing_is_restarted_then_stops_the_stack():
    fast = RestartPolicy(max_restarts=2, first_backoff_s=0.05, max_backoff_s=0.1)
    stack = Stack(StackConfig(restart=fast, perception=False), echo=False)
    crashy = [sys.executable, "-c", "print('READY crashy', flush=True); raise SystemExit(3)"]
    stack.children.append(Child("crashy", crashy, echo=False))
    lines: list[str] = []
    try:
        assert supervise(stack, threading.Event(), lines.append) == 1
    finally:
        stack.stop()
    assert lines[0] == "crashy exited with code 3; restart 1 of 2 in 0.05 s"
    assert "crashy exited with code 3; restart 2 of 2 in 0.1 s" in lines, lines
    assert lines[-1] == "crashy exited with code 3 and kept crashing (2 restarts within 300 s); stopping the stack"
