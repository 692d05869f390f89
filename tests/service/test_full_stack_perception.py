"""The full stack in lockstep — router, PyBullet sim with its camera, the C++ perception sidecar and
the service: learn on X from 10 pushes, then track the 0.15 m circle with poses from perception."""

from __future__ import annotations

import pytest
from unopush.stack.sidecar import find_perception_binary

from tests.service.stack import ServiceStack, goal

# the lockstep run renders ~3000 frames (~60-130 ms each with the CPU renderer): on a loaded 2-core
# machine that alone passes the suite's 300 s default, so this test gets its own bound
pytestmark = [pytest.mark.integration, pytest.mark.timeout(1200),
              pytest.mark.skipif(find_perception_binary() is None, reason="uno-perception not built (make cpp)")]

MAE_BOUND_MM = 5.0   # circle r = 0.15 m with perception poses (sidecar error ~0.2 mm on these renders)


def test_circle_tracked_with_perception_poses(tmp_path):
    stack = ServiceStack(tmp_path, perception=True).start()
    try:
        learn = goal(reference=None, models={"source": "learn", "pushes": 10, "save_as": "x-perc"})
        assert stack.send(learn)["accepted"]
        assert stack.wait_result(learn["goal_id"], 600).status == "succeeded"
        stack.reset()
        track = goal(models={"source": "model", "name": "x-perc"})
        reply = stack.send(track)
        assert reply["accepted"], reply
        result = stack.wait_result(track["goal_id"], 900)
        assert result.status == "succeeded", result.reason
        assert result.pose_source == "perception"
        assert result.mae_mm is not None and result.mae_mm < MAE_BOUND_MM, result
    finally:
        stack.stop()
