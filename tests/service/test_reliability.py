"""Reliability of the real stack (router in this process, sim and service processes): hostile payloads
get valid replies and reach no internals, a bad goal never wedges the service, every retract reaches
its height, peers that die or freeze end goals with a reason, the client notices a dead service, orphaned
temp files go, and the stack survives a router restart. docs/reliability.md lists what each test covers."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from unopush.protocol import MAX_JSON_DEPTH, GoalReply, decode
from unopush.service.model_store import STALE_TEMP_S
from unopush.transport.session import open_router

from tests.service.stack import AsyncGoalClient, ServiceStack, goal
from tests.support.processes import BIN

pytestmark = pytest.mark.integration

STOPPED_SPEED_MPS = 0.002    # "the pusher stopped": tip speed below 2 mm/s
RETRACT_TOL_M = 0.005        # the tip ends this close to push height + retract
FAST_REPLY_S = 2.0           # a hostile goal is refused well within this (the event loop stays free)
CLI_NOTICE_S = 10.0          # `unopush track` exits this soon after the service died


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    s = ServiceStack(tmp_path_factory.mktemp("rel")).start()
    yield s
    s.stop()


def deep(depth: int) -> bytes:
    return b'{"schema": 1, "goal_id": "deep", "x": ' + b"[" * depth + b"]" * depth + b"}"


HOSTILE_GOALS = [
    (deep(1000), "nested"),
    (deep(100_000), "nested"),
    (json.dumps(goal("wp1", anchor="table", reference={"kind": "waypoints", "points": [[0, 0], [1e12, 0]]})).encode(),
     "beyond the limit"),
    (json.dumps(goal("wp2", anchor="table", reference={"kind": "waypoints", "points": [[0, 0], [9, 0], [-9, 0]]})
                ).encode(), "above the limit"),
    (json.dumps(goal("sc1", schema="v" * 5000)).encode(), "schema"),
    (json.dumps(goal("sd1", mpc={"seed": -1})).encode(), "mpc.seed"),
    (json.dumps(goal("ty1", mpc={"horizon": True})).encode(), "mpc.horizon"),
    (json.dumps(goal("ty2", speed_mps="0.05")).encode(), "speed_mps"),
    (json.dumps(goal("ty3", schema=1.0)).encode(), "schema"),
    (json.dumps(goal(".")).encode(), "goal_id"),
    (json.dumps(goal("..")).encode(), "goal_id"),
    (json.dumps(goal("---")).encode(), "goal_id"),
]


async def test_hostile_goals_get_valid_replies_fast_and_change_nothing(stack):
    before = set(stack.tmp.iterdir())
    client = AsyncGoalClient(stack)
    try:
        rejected0 = (await client.query(stack.keys.status("service")))["counters"]["goals_rejected"]
        for payload, needle in HOSTILE_GOALS:
            t0 = time.monotonic()
            reply = decode(GoalReply, json.dumps(await client.send(payload)).encode())  # the reply itself is valid
            assert time.monotonic() - t0 < FAST_REPLY_S, needle
            assert not reply.accepted and reply.code == "invalid", reply
            assert needle in reply.reason, reply.reason
        status = await client.query(stack.keys.status("service"))
    finally:
        client.close()
    assert status["counters"]["goals_rejected"] == rejected0 + len(HOSTILE_GOALS)  # counted exactly
    assert status["detail"]["active_goal"] is None
    assert set(stack.tmp.iterdir()) == before  # in particular no result.json next to the runs folder


def test_hostile_payloads_on_the_other_queryables_get_replies(stack):
    bomb = b'{"schema": 1, "x": ' + b"[" * 5000 + b"]" * 5000 + b"}"
    for key, field in ((stack.keys.goal_cancel, "error"), (stack.keys.goal_result_query, "error"),
                       (stack.keys.ee_cmd, "reason"), (stack.keys.lease_acquire, "reason"),
                       (stack.keys.sim_reset, "reason")):
        replies = stack.get_json(key, bomb)
        assert replies, f"no reply on {key}"
        assert f"limit of {MAX_JSON_DEPTH}" in replies[0][field], replies[0]
    assert stack.sim.alive and stack.service.alive


async def test_a_goal_after_a_bad_one_runs_cancel_ends_it_and_the_retract_reaches_its_height(stack):
    stack.reset()
    info = stack.status("endpoint")["endpoint"]
    client = AsyncGoalClient(stack)
    try:
        assert (await client.send(goal("bad-seed", mpc={"seed": -1})))["code"] == "invalid"
        g = goal(reference=None, models={"source": "learn", "pushes": 10, "save_as": "never"})
        assert (await client.send(g))["accepted"]
        pushing = await asyncio.to_thread(stack.wait_ee, lambda st: st["position"][2] < info["push_height_m"] + 0.002)
        assert pushing["status"] == "moving"  # down at push height: the retract has its full way to go
        cancel = await client.cancel(g["goal_id"])
        result = await client.result(g["goal_id"], 30.0)
    finally:
        client.close()
    assert cancel["cancelled"] == [g["goal_id"]] and result.status == "canceled", (cancel, result)
    state = stack.ee_state()
    assert state["status"] != "moving"
    lifted = info["push_height_m"] + info["retract_m"]
    assert abs(state["position"][2] - lifted) < RETRACT_TOL_M, (state, "retract cut short")
    assert "timeout" not in state["reason"]


async def test_a_lost_perception_stops_the_pusher_and_aborts_with_the_reason(stack):
    stack.reset()
    token = stack.session.liveliness().declare_token(stack.keys.alive("perception"))
    client = AsyncGoalClient(stack)
    try:
        await asyncio.sleep(0.5)  # the service sees perception alive: goals now depend on it
        g = goal(reference=None, models={"source": "learn", "pushes": 10, "save_as": "never"})
        feedback = client.feedback(g["goal_id"])
        assert (await client.send(g))["accepted"]
        await asyncio.wait_for(feedback.get(), 20.0)
        token.undeclare()  # perception "killed"
        result = await client.result(g["goal_id"], 30.0)
    finally:
        client.close()
    assert result.status == "aborted" and "perception disappeared" in result.reason
    await asyncio.sleep(1.0)
    assert float(np.linalg.norm(stack.ee_state()["velocity"][:2])) < STOPPED_SPEED_MPS


def test_the_service_removes_orphaned_temp_files_when_it_starts(stack):
    stack.service.stop()
    store = stack.tmp / "models"
    store.mkdir(exist_ok=True)
    orphan, recent = store / ".m.json.k1ll3d.tmp", store / ".m.json.busy.tmp"
    orphan.write_text("{half")
    recent.write_text("{half")
    old = time.time() - STALE_TEMP_S - 10
    os.utime(orphan, (old, old))
    stack.start_service()
    stack.wait_ready()
    assert not orphan.exists() and recent.exists()
    recent.unlink()


def test_track_exits_with_a_clear_error_when_the_service_dies(stack):
    stack.reset()
    cli = subprocess.Popen([str(BIN / "unopush"), "track", "circle", "--learn", "10", *stack.common],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30.0
        while (stack.status("service") or {}).get("detail", {}).get("active_goal") is None:
            assert time.monotonic() < deadline, "the goal never started"
            time.sleep(0.2)
        stack.service.signal(signal.SIGKILL)
        died = time.monotonic()
        _, err = cli.communicate(timeout=CLI_NOTICE_S + 5)
        noticed_s = time.monotonic() - died
    finally:
        if cli.poll() is None:
            cli.kill()
    assert cli.returncode == 3, err
    assert "service went away" in err and noticed_s < CLI_NOTICE_S, (noticed_s, err)
    stack.service.stop()
    stack.start_service()
    stack.wait_ready()


async def test_the_stack_survives_a_router_restart(stack):
    stack.router.close()
    time.sleep(1.0)
    stack.router = open_router(stack.endpoint)
    stack.wait_ready(timeout_s=60.0)
    client = AsyncGoalClient(stack)
    try:
        g = goal(reference=None, models={"source": "learn", "pushes": 10, "save_as": "never"})
        assert (await client.send(g))["accepted"]
        assert (await client.cancel(g["goal_id"]))["cancelled"] == [g["goal_id"]]
        assert (await client.result(g["goal_id"], 30.0)).status == "canceled"
    finally:
        client.close()
