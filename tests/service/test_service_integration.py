"""The control service over a real router with the real PyBullet sim process (lockstep, true poses,
no camera so it runs fast): goals are accepted or rejected with reasons, a learned model tracks a
circle, cancel stops the pusher, a second goal is refused while one runs, a dead simulator aborts
the goal while the service stays up, and a stored model survives a service restart."""

from __future__ import annotations

import asyncio
import json
import math
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from unopush.core.gp import PushModels
from unopush.protocol import MAX_MESSAGE_BYTES
from unopush.service.record_reader import read_record

from tests.service.stack import AsyncGoalClient, ServiceStack, goal
from tests.support.processes import BIN

pytestmark = pytest.mark.integration

MAE_BOUND_MM = 5.0          # circle r = 0.15 m, true poses, model learned on the same object, N = 10
LEARN_TIMEOUT_S = 300.0
TRACK_TIMEOUT_S = 400.0
STOPPED_SPEED_MPS = 0.002   # "the pusher stopped": tip speed below 2 mm/s
MAX_SAFETY_REACTION_S = 3.0  # a frozen endpoint ends the goal within this (rules fire at 0.3-1 s, + retract)


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    s = ServiceStack(tmp_path_factory.mktemp("svc")).start()
    yield s
    s.stop()


@pytest.fixture(scope="module")
def learned(stack):
    """A model learned from 10 pushes on X, saved as 'x-test'."""
    g = goal(reference=None, models={"source": "learn", "pushes": 10, "save_as": "x-test"})
    reply = stack.send(g)
    assert reply["accepted"], reply
    result = stack.wait_result(g["goal_id"], LEARN_TIMEOUT_S)
    assert result.status == "succeeded", result.reason
    # the service logs the new model's inverse check (read now: later tests restart the service)
    assert "learned from 10 pushes: Gamma(Gamma^-1(g)) misses the wish" in stack.service.output()
    return "x-test"


@pytest.mark.parametrize("payload, code, needle", [
    (b'{"schema": 1, "goal_id": "n1", "reference": {"kind": "circle", "radius_m": NaN}}', "invalid", "NaN"),
    (b"", "invalid", "empty"),
    (json.dumps(goal("u1", colour="red")).encode(), "invalid", "colour"),
    (json.dumps(goal("s1", schema=7)).encode(), "invalid", "schema"),
    (b'{"schema": 1, "goal_id": "o1", "reference": {"kind": "circle"}, "pad": "' + b"x" * MAX_MESSAGE_BYTES + b'"}',
     "invalid", "exceeds"),
    (json.dumps(goal("w1", reference={"kind": "circle", "radius_m": 0.9})).encode(), "out_of_workspace", "workspace"),
    (json.dumps(goal("t1", anchor="table", reference={"kind": "waypoints", "points": [[0, 0], [0.5, 0]]})).encode(),
     "out_of_workspace", "workspace"),
    (json.dumps(goal("m1", models={"source": "model", "name": "nope"})).encode(), "unknown_model", "nope"),
    (json.dumps(goal("e1", reference={"kind": "waypoints", "points": []})).encode(), "invalid", "reference"),
])
async def test_bad_goals_are_rejected_with_a_reason_and_change_nothing(stack, payload, code, needle):
    client = AsyncGoalClient(stack)
    try:
        reply = await client.send(payload)
        status = await client.query(stack.keys.status("service"))
    finally:
        client.close()
    assert reply["accepted"] is False
    assert reply["code"] == code
    assert needle.lower() in reply["reason"].lower()
    assert status["detail"]["active_goal"] is None


def test_learned_model_tracks_a_circle_from_the_cli(stack, learned):
    stack.reset()
    out = subprocess.run([str(BIN / "unopush"), "track", "circle", "--radius", "0.15", "--model", learned,
                          *stack.common, "--json"], capture_output=True, text=True, timeout=TRACK_TIMEOUT_S)
    assert out.returncode == 0, out.stdout + out.stderr + stack.process_report()
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert set(result) >= {"goal_id", "status", "mae_mm", "max_error_mm", "steps", "duration_s", "pose_source",
                           "record"}
    assert result["status"] == "succeeded"
    assert result["mae_mm"] < MAE_BOUND_MM, result
    assert result["pose_source"] == "truth"
    for name in ("run.mcap", "result.json", "path.png"):
        assert (Path(result["record"]) / name).exists(), name
    record = read_record(Path(result["record"]) / "run.mcap")  # docs/records.md
    assert record.complete and record.channels["/object/pose"][0] == "foxglove.PoseInFrame"
    assert record.counts["/reference"] == 1 and record.counts["/goal"] == 1 and "model" in record.metadata
    assert 0 < record.counts["/feedback"] == record.counts["/object/pose"] <= result["steps"]


def test_status_cli_answers_with_every_component(stack):
    out = subprocess.run([str(BIN / "unopush"), "status", *stack.common, "--json"], capture_output=True, text=True,
                         timeout=30)
    assert out.returncode == 0, out.stderr
    components = json.loads(out.stdout.strip().splitlines()[-1])["components"]
    assert {"service", "endpoint"} <= set(components)
    assert components["service"]["detail"]["clock"] == "lockstep"


def test_status_cli_fails_without_a_service(router_endpoint):
    out = subprocess.run([str(BIN / "unopush"), "status", "--connect", router_endpoint, "--prefix", "uno/none"],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 3


async def test_feedback_flows_a_second_goal_is_busy_and_cancel_stops_the_pusher(stack, learned):
    stack.reset()
    client = AsyncGoalClient(stack)
    try:
        first = goal(models={"source": "model", "name": learned})
        feedback = client.feedback(first["goal_id"])
        assert (await client.send(first))["accepted"]
        seen = [await asyncio.wait_for(feedback.get(), 10.0) for _ in range(20)]
        assert [f["tick"] for f in seen] == sorted(f["tick"] for f in seen)
        assert {f["state"] for f in seen} <= {"tracking"} and all(f["goal_id"] == first["goal_id"] for f in seen)
        assert all(f["tick_late_ms"] is None for f in seen)  # lockstep: sim time waits for the loop
        detail = (await client.query(stack.keys.status("service")))["detail"]
        assert detail["active_goal"] == first["goal_id"] and detail["rollout_precision"] == "float32"
        second = await client.send(goal(models={"source": "model", "name": learned}))
        assert second["accepted"] is False and second["code"] == "busy"
        cancel = await client.cancel(first["goal_id"])
        assert cancel["cancelled"] == [first["goal_id"]]
        result = await client.result(first["goal_id"], 30.0)
    finally:
        client.close()
    assert result.status == "canceled"
    await asyncio.sleep(1.0)
    speed = float(np.linalg.norm(stack.ee_state()["velocity"][:2]))
    assert speed < STOPPED_SPEED_MPS


def test_stored_model_survives_a_service_restart(stack, learned):
    before = stack.get_json(stack.keys.model(learned), json.dumps({"schema": 1, "name": learned}).encode())[0]
    stack.service.stop()
    stack.start_service()
    stack.wait_ready()
    after = stack.get_json(stack.keys.model(learned), json.dumps({"schema": 1, "name": learned}).encode())[0]
    assert after["summary"]["checksum"] == before["summary"]["checksum"]
    U = np.random.default_rng(1).uniform([0, -0.2], [2 * math.pi, 0.2], size=(32, 2))
    a, b = PushModels.from_dict(before["model"]), PushModels.from_dict(after["model"])
    assert np.array_equal(a.forward(U), b.forward(U))
    index = stack.get_json(stack.keys.models_index)[0]
    assert learned in [m["name"] for m in index["models"]]


async def test_killing_the_sim_aborts_the_goal_and_the_service_stays_up(tmp_path):
    s = ServiceStack(tmp_path).start()
    client = AsyncGoalClient(s)
    try:
        # 60 pushes: still exploring after 3 s on a machine much faster than this one
        g = goal(reference=None, models={"source": "learn", "pushes": 60, "save_as": "never"})
        reply = await client.send(g)
        assert reply["accepted"], reply
        await asyncio.sleep(3.0)
        s.sim.signal(signal.SIGKILL)
        result = await client.result(g["goal_id"], 30.0)
        assert result.status == "aborted"
        assert "endpoint" in result.reason or "clock" in result.reason
        status = await client.query(s.keys.status("service"))
        assert status["counters"]["aborted"] == 1
        again = await client.send(goal(reference=None, models={"source": "learn", "pushes": 10, "save_as": "n2"}))
        assert again["accepted"] is False and again["code"] == "not_ready"  # no endpoint: refused, still up
    finally:
        client.close()
        s.stop()


async def test_realtime_goal_aborts_when_poses_go_stale(tmp_path):
    """Wall-clock mode: freezing the sim (SIGSTOP) stops the poses; the goal aborts at once with the
    reason and the pusher is commanded to stop; the service stays up."""
    s = ServiceStack(tmp_path, lockstep=False).start()
    client = AsyncGoalClient(s)
    try:
        g = goal(reference=None, models={"source": "learn", "pushes": 10, "save_as": "rt"})
        feedback = client.feedback(g["goal_id"])
        assert (await client.send(g))["accepted"]
        first = await asyncio.wait_for(feedback.get(), 10.0)
        assert first["state"] == "exploring"
        assert first["tick_late_ms"] >= 0.0  # the wall clock: every tick says how late the loop woke
        s.sim.signal(signal.SIGSTOP)
        frozen = time.monotonic()
        try:
            result = await client.result(g["goal_id"], 20.0)
            reaction_s = time.monotonic() - frozen
        finally:
            s.sim.signal(signal.SIGCONT)
        assert result.status == "aborted"
        assert result.timing["tick_lateness_ms_max"] >= result.timing["tick_lateness_ms_p99"] >= 0.0, result.timing
        assert result.timing["tick_overruns"] >= 0.0
        # whichever safety rule fires first: stale poses (0.3 s), an unanswered command (1 s), or the
        # endpoint's liveliness lease (~2.75 s); no retract after an unanswered stop
        assert any(w in result.reason for w in ("stale", "did not answer", "disappeared")), result.reason
        assert reaction_s < MAX_SAFETY_REACTION_S, reaction_s
        status = await client.query(s.keys.status("service"))
        assert status["state"] == "idle"
    finally:
        client.close()
        s.stop()


def test_models_cli_lists_shows_and_refuses_unknown(stack, learned):
    def run(*args):
        return subprocess.run([str(BIN / "unopush"), "models", *args, *stack.common, "--json"], capture_output=True,
                              text=True, timeout=30)

    listed = run("list")
    assert listed.returncode == 0, listed.stderr
    assert learned in [m["name"] for m in json.loads(listed.stdout.strip().splitlines()[-1])["models"]]
    shown = run("show", learned)
    assert shown.returncode == 0, shown.stderr
    detail = json.loads(shown.stdout.strip().splitlines()[-1])
    assert detail["summary"]["pushes"] == 10 and detail["summary"]["checksum"].startswith("sha256:")
    assert detail["model"]["format"] == "unopush.models/1"
    check = detail["check"]  # Gamma against Gamma^-1 over 16 wished directions
    assert check["directions"] == 16 and 0 <= check["wrong"] <= 16
    assert 0.0 <= check["median_deg"] <= check["max_deg"] <= 180.0 and check["step_m"] > 0
    human = subprocess.run([str(BIN / "unopush"), "models", "show", learned, *stack.common], capture_output=True,
                           text=True, timeout=30)
    assert human.returncode == 0 and "inverse check: Gamma(Gamma^-1(g)) misses" in human.stdout, human.stderr
    missing = run("rm", "no-such-model")
    assert missing.returncode == 1
