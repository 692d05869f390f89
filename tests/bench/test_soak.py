"""`unopush bench soak` runs back-to-back wall-clock goals with the perception sidecar in the loop on
a stack of its own and prints one JSON object: goals, failures, timing and the children's memory.

The timing targets (overruns, jitter) are measured, not asserted: the test runs on shared machines.
The service's pose bound and the sim's frame rate are relaxed for the same reason (on a loaded 2-core
machine a 640x480 frame takes ~200 ms to render, and the default 0.3 s pose bound aborts goals)."""

from __future__ import annotations

import json
import subprocess

import pytest
from unopush.stack.sidecar import find_perception_binary

from tests.support.processes import BIN

pytestmark = [pytest.mark.integration,
              pytest.mark.skipif(find_perception_binary() is None,
                                 reason="the perception sidecar uno-perception is not built (make cpp)")]

CHILDREN = ("router", "sim", "perception", "service")


def test_a_two_minute_soak_reports_goals_timing_and_memory(tmp_path):
    config = tmp_path / "service.json"
    config.write_text(json.dumps({"loop": {"pose_stale_s": 1.0}}))
    proc = subprocess.run([str(BIN / "unopush"), "bench", "soak", "--minutes", "2", "--json", "--camera-hz", "10",
                           "--service-config", str(config), "--store", str(tmp_path / "models"),
                           "--runs", str(tmp_path / "runs")], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["bench"] == "soak" and out["minutes"] == 2
    assert out["goals"] >= 1 and out["failed"] == 0, out
    for key in ("overruns", "jitter_p50_ms", "jitter_p99_ms", "jitter_max_ms", "feedback_gap_max_ms"):
        assert isinstance(out[key], int | float) and out[key] >= 0, out
    # every tick's lateness came with its feedback (a 3 cm circle is hundreds of ticks)
    assert out["ticks_timed"] >= 100 and out["jitter_p50_ms"] <= out["jitter_p99_ms"] <= out["jitter_max_ms"], out
    assert set(out["rss_mb"]) == set(CHILDREN) == set(out["rss_growth_pct"]), out
    for name in CHILDREN:
        assert out["rss_mb"][name]["first_goal"] > 0 and out["rss_mb"][name]["end"] > 0, out
        assert isinstance(out["rss_growth_pct"][name], float), out
        # the anonymous part (what a leak grows) is part of the resident memory
        assert 0 < out["anon_mb"][name]["end"] <= out["rss_mb"][name]["end"], out
    # the service maps no Zenoh shared-memory pool (ServiceConfig's zenoh.shared_memory = False); the sim
    # has one for its camera frames
    assert out["shmem_mb_end"]["service"] < 1.0 and out["shmem_mb_end"]["sim"] >= 16.0, out
    assert len(out["service_anon_mb_after_goal"]) == len(out["service_rss_mb_after_goal"]) == out["goals"], out
