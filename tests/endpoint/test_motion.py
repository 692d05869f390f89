"""The shared path follower: the command timeout stops a streamed path, never a retract."""

from __future__ import annotations

import numpy as np
from unopush.endpoint.motion import Motion, command_timed_out

PUSH_H, LIFT = 0.02, 0.10


def follower() -> Motion:
    return Motion(PUSH_H, LIFT, np.array([0.0, 0.0, PUSH_H]))


def test_a_path_left_without_commands_times_out():
    m = follower()
    m.path([[0.1, 0.0]], 0.05, seq=1)
    assert not command_timed_out(m, m.moving, idle_s=0.4, timeout_s=0.5)
    assert command_timed_out(m, m.moving, idle_s=0.6, timeout_s=0.5)
    assert not command_timed_out(m, m.moving, idle_s=60.0, timeout_s=0.0)  # 0: off
    m.stop()
    assert not command_timed_out(m, m.moving, idle_s=60.0, timeout_s=0.5)


def test_a_retract_is_exempt_and_reaches_its_height():
    m = follower()
    m.path([[0.1, 0.0]], 0.05, seq=1)
    m.safe(0.1, seq=2)  # the last command of a goal: nothing follows it
    dt, t = 1 / 240, 0.0
    while m.moving:
        assert not command_timed_out(m, m.moving, idle_s=t, timeout_s=0.5)
        m.advance(dt)
        t += dt
    assert t > 0.5  # the retract outlasts the timeout (1 s at 0.1 m/s)
    assert m.status == "done" and np.isclose(m.pos[2], PUSH_H + LIFT)


def test_a_path_after_a_retract_is_guarded_again():
    m = follower()
    m.safe(0.1, seq=1)
    m.path([[0.1, 0.0]], 0.05, seq=2)
    assert m.kind == "path" and command_timed_out(m, m.moving, idle_s=0.6, timeout_s=0.5)
