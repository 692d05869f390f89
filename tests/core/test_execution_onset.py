"""Motion onset: a pose that flickers while the object stands still (perception alternating between two
values 0.004 rad apart) is not a contact; a real push still starts at the first tick of motion."""

from __future__ import annotations

import numpy as np
from unopush.core.execution import ExecutionConfig, PushExecutor
from unopush.core.synthetic import CYLINDER_X, SyntheticPushWorld

STILL = np.array([0.0, 0.0, 0.0])
FLICKER = np.array([0.0, 0.0, 0.004])  # above onset_rotation_rad (0.003)


def _approach(ex: PushExecutor, pusher: np.ndarray) -> None:
    ex.start(np.array([0.0, 0.0]), STILL, pusher)  # P on +x at R = 0.12 m, pushing toward -x
    assert ex.tick(STILL, pusher).phase == "approach"


def test_a_flickering_pose_of_a_still_object_does_not_start_a_push():
    ex = PushExecutor(ExecutionConfig(fast_approach=False))
    pusher = np.array([0.12, 0.0])
    _approach(ex, pusher)
    phases = []
    for k in range(12):  # the pusher walks in along the line; the pose alternates
        step = ex.tick(FLICKER if k % 2 == 0 else STILL, pusher)
        assert step.finished is None
        phases.append(step.phase)
        pusher = step.path[-1]
    assert phases[1::2] == ["approach"] * 6  # every onset was undone a tick later
    assert ex.onset_flickers == 6
    assert ex.contact_radius_max == 0.0 and len(ex.hull.points) == 0  # nothing learned beside the object
    assert pusher[0] < 0.12 - 0.02  # and the approach went on


def test_a_real_push_starts_at_the_first_moved_tick_and_learns_every_contact():
    cfg = ExecutionConfig()
    world = SyntheticPushWorld(CYLINDER_X, pose_xyt=(0.0, 0.0, 0.0), pusher_xy=(0.12, 0.0),
                               rng=np.random.default_rng(0))
    ex = PushExecutor(cfg)
    ex.start(np.array([0.0, 0.0]), world.pose, world.pusher)
    push_ticks, outcome = 0, None
    for _ in range(200):
        step = ex.tick(world.pose, world.pusher)
        if step.finished is not None:
            outcome = step.finished
            break
        push_ticks += step.phase == "push"
        world.step(step.path, step.speed_mps, cfg.tick_s)
    assert outcome is not None and outcome.touched and ex.onset_flickers == 0
    assert len(ex.hull.points) == push_ticks  # one contact point per tick in contact, the onset's too
    assert ex.contact_radius_max > 0.0
