"""Lockstep pose dropouts (service.pose_dropout): hold, back off away from the object, then abort
with a reason that tells an occluded tag from a stalled perception or sim."""

from __future__ import annotations

import numpy as np
from unopush.service.config import LoopConfig
from unopush.service.pose_dropout import PoseDropout, backoff_target


def _dropout() -> PoseDropout:
    c = LoopConfig()
    return PoseDropout(c.pose_hold_ticks, c.pose_backoff_ticks, c.pose_backoff_m, c.occlusion_radius_m)


def test_hold_then_back_off_then_abort_naming_occlusion():
    d = _dropout()
    pusher, obj = np.array([0.10, 0.05]), np.array([0.0, 0.05])
    actions = [d.miss(pusher, obj) for _ in range(5 + 15 + 1)]
    assert actions == ["hold"] * 5 + ["back_off"] * 15 + ["abort"]
    assert np.allclose(d.target, [0.13, 0.05])  # 3 cm straight away from the object
    assert d.reason() == ("no pose for 21 ticks with the pusher 100 mm from the object's centre: "
                          "the tag is probably occluded")


def test_a_far_pusher_means_perception_or_sim_stalled():
    d = _dropout()
    for _ in range(21):
        action = d.miss([0.0, -0.3], [0.0, 0.0])
    assert action == "abort" and d.reason().endswith("300 mm from the object (perception or sim stalled)")


def test_a_pose_that_comes_back_resets_the_count():
    d = _dropout()
    for _ in range(7):
        d.miss([0.05, 0.0], [0.0, 0.0])
    assert d.target is not None and d.backoffs == 1
    d.seen()
    assert d.missed == 0 and d.target is None and d.miss([0.05, 0.0], [0.0, 0.0]) == "hold"


def test_backoff_direction_when_the_pusher_is_on_the_centre():
    assert np.allclose(backoff_target([0.0, 0.0], [0.0, 0.0], 0.03), [-0.03, 0.0])
