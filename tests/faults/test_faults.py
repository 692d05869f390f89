"""The fault suite: real processes (a router in this process, the sim and the service as processes,
the C++ sidecar where built) are killed, frozen or cut off mid-goal, and each reaction is measured
against its documented bound (docs/reliability.md, "Fault suite") and printed as a figure after the
run (tests/faults/figures.py).

Kills during a model save or a record write are in tests/service/test_model_store.py and
tests/service/test_records.py; `unopush up` restarting a crashed child in tests/service/test_up.py."""

from __future__ import annotations

import asyncio
import json
import queue
import signal
import threading
import time
from collections.abc import Callable

import pytest
from unopush.protocol import GoalResult, ObjectPose, TruthPose, decode
from unopush.service.config import LoopConfig
from unopush.stack.sidecar import find_perception_binary
from unopush.transport.session import open_router, open_session

from tests.faults.figures import record
from tests.service.stack import AsyncGoalClient, ServiceStack, goal

pytestmark = pytest.mark.integration

TICK_S = 1.0 / LoopConfig().rate_hz
POSE_STALE_S = LoopConfig().pose_stale_s
STALE_STOP_BOUND_S = POSE_STALE_S + 2 * TICK_S   # the stop command within 2 ticks of the pose going stale
ENDPOINT_KILL_ABORT_BOUND_S = 0.5                 # a killed endpoint ends the goal `aborted`
SERVICE_KILL_RELEASE_BOUND_S = 0.1                # a killed service: the endpoint stops and frees the lease
ROUTER_REJOIN_BOUND_S = 3.0                       # every process back on a restarted router
PERCEPTION_KILL_STOP_BOUND_S = 0.5                # a killed sidecar: the service stops the pusher
EXPLORE = {"reference": None, "models": {"source": "learn", "pushes": 60, "save_as": "never"}}


class Watch:
    """Arrival wall times of the samples on one key, decoded as JSON, from a subscriber."""

    def __init__(self, session, key: str):
        self.samples: queue.Queue = queue.Queue()
        self._sub = session.declare_subscriber(key, lambda s: self.samples.put((time.monotonic(),
                                                                                  json.loads(s.payload.to_bytes()))))

    def first(self, predicate, after: float, timeout_s: float) -> float | None:
        """The arrival time of the first sample after ``after`` that satisfies ``predicate``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                t, msg = self.samples.get(timeout=0.05)
            except queue.Empty:
                continue
            if t >= after and predicate(msg):
                return t
        return None

    def close(self) -> None:
        self._sub.undeclare()


class PoseRelay:
    """Plays the perception sidecar: republishes the sim's ground truth as object poses until cut, so
    the test knows to the microsecond when the last pose went out."""

    def __init__(self, stack: ServiceStack):
        self._pub = stack.session.declare_publisher(stack.keys.object_pose)
        self._lock = threading.Lock()
        self._on, self._seq, self.last_sent = True, 0, 0.0
        self._sub = stack.session.declare_subscriber(stack.keys.sim_truth, self._relay)

    def _relay(self, sample) -> None:
        truth = decode(TruthPose, sample.payload.to_bytes())
        with self._lock:
            if not self._on:
                return
            pose = ObjectPose(seq=self._seq, stamp_s=truth.stamp_s, publish_wall_s=time.time(), x=truth.x,
                              y=truth.y, theta=truth.theta, object=truth.object, source="perception")
            self._pub.put(pose.to_bytes())
            self._seq += 1
            self.last_sent = time.monotonic()

    def cut(self) -> float:
        with self._lock:
            self._on = False
            return self.last_sent

    def close(self) -> None:
        self._sub.undeclare()
        self._pub.undeclare()


def pusher_stopped(state: dict) -> bool:
    """``ee/state`` shows the pusher stopped (by a stop command, a lost lease or the command timeout) or
    in the safe retract that follows a stop, a purely upward move no push path makes (``ee/cmd`` is a
    queryable, so the commands themselves are not seen by a subscriber)."""
    vx, vy, vz = state["velocity"]
    return state["status"] == "stopped" or (state["status"] == "moving" and vz > 1e-3 and abs(vx) + abs(vy) < 1e-4)


def moving_for_service(state: dict) -> bool:
    return state["status"] == "moving" and state.get("holder") == "service"


async def start_pushing(stack: ServiceStack, client: AsyncGoalClient) -> str:
    """An exploration goal, returned once the endpoint moves the pusher for the service."""
    g = goal(**EXPLORE)
    assert (await client.send(g))["accepted"]
    await asyncio.to_thread(stack.wait_ee, moving_for_service, 30.0)
    return g["goal_id"]


async def time_to_stop(stack: ServiceStack, fault: Callable[[], float]) -> tuple[float, GoalResult]:
    """Start pushing, inject ``fault`` (it returns the monotonic time the fault counts from), and return
    the seconds until ``ee/state`` shows the pusher stopped, with the goal's result."""
    client, states = AsyncGoalClient(stack), Watch(stack.session, stack.keys.ee_state)
    try:
        goal_id = await start_pushing(stack, client)
        since = fault()
        stopped = await asyncio.to_thread(states.first, pusher_stopped, since, 10.0)
        result = await client.result(goal_id, 30.0)
    finally:
        states.close()
        client.close()
    assert stopped is not None, "the pusher never stopped"
    return stopped - since, result


@pytest.fixture
def realtime_stack(tmp_path):
    s = ServiceStack(tmp_path, lockstep=False).start()
    yield s
    s.stop()


@pytest.fixture
def relayed_stack(tmp_path):
    """Wall clock, no camera, poses from a PoseRelay instead of the sim."""
    s = ServiceStack(tmp_path, lockstep=False)
    s.sim_args = ("--no-camera",)
    s.start_router()
    s.session = open_session(s.client_config())
    s.start_sim()
    s.relay = PoseRelay(s)
    s.start_service()
    s.wait_ready()
    yield s
    s.relay.close()
    s.stop()


async def test_poses_that_stop_coming_stop_the_pusher_within_two_ticks(relayed_stack):
    stopped_s, result = await time_to_stop(relayed_stack, relayed_stack.relay.cut)
    figure = record("poses stop: pusher stopped after the last pose", stopped_s, STALE_STOP_BOUND_S)
    assert result.status == "aborted" and "stale" in result.reason, result
    assert figure.within, figure


async def test_a_killed_endpoint_aborts_the_goal_within_half_a_second(realtime_stack):
    s = realtime_stack
    client = AsyncGoalClient(s)
    try:
        goal_id = await start_pushing(s, client)
        results = s.results(goal_id)
        s.sim.signal(signal.SIGKILL)
        killed = time.monotonic()
        result = await asyncio.to_thread(results.get, True, 10.0)
        aborted_s = time.monotonic() - killed
    finally:
        client.close()
    figure = record("endpoint killed: goal aborted", aborted_s, ENDPOINT_KILL_ABORT_BOUND_S)
    assert result.status == "aborted" and ("endpoint" in result.reason or "disappeared" in result.reason), result
    assert figure.within, figure


async def test_a_killed_service_stops_the_arm_and_frees_the_lease_within_100_ms(realtime_stack):
    s = realtime_stack
    client, states = AsyncGoalClient(s), Watch(s.session, s.keys.ee_state)
    try:
        await start_pushing(s, client)
        s.service.signal(signal.SIGKILL)
        killed = time.monotonic()
        freed = await asyncio.to_thread(states.first, lambda m: m.get("holder") is None and m["status"] != "moving",
                                        killed, 10.0)
    finally:
        states.close()
        client.close()
    assert freed is not None, "the endpoint kept the lease or kept moving"
    figure = record("service killed: arm stopped, lease free", freed - killed, SERVICE_KILL_RELEASE_BOUND_S)
    assert figure.within, figure
    s.service.stop()
    s.start_service()
    s.wait_ready()


async def test_a_restarted_router_is_rejoined_within_3_s_and_the_next_goal_runs(tmp_path):
    s = ServiceStack(tmp_path).start()
    client = None
    try:
        s.router.close()
        time.sleep(1.0)
        s.router = open_router(s.endpoint)
        back = time.monotonic()
        s.wait_ready(timeout_s=30.0)
        rejoined_s = time.monotonic() - back
        client = AsyncGoalClient(s)
        g = goal(**EXPLORE)
        reply = await client.send(g)
        cancel = await client.cancel(g["goal_id"])
        result = await client.result(g["goal_id"], 30.0)
    finally:
        if client is not None:
            client.close()
        s.stop()
    figure = record("router restarted: service sees endpoint and pose", rejoined_s, ROUTER_REJOIN_BOUND_S)
    assert reply["accepted"] and cancel["cancelled"] == [g["goal_id"]] and result.status == "canceled"
    assert figure.within, figure


@pytest.mark.skipif(find_perception_binary() is None, reason="the C++ sidecar is not built (make cpp)")
async def test_a_killed_perception_sidecar_stops_the_pusher(tmp_path):
    s = ServiceStack(tmp_path, perception=True).start()

    def kill_sidecar() -> float:
        s.sidecar.signal(signal.SIGKILL)
        return time.monotonic()

    try:
        stopped_s, result = await time_to_stop(s, kill_sidecar)
    finally:
        s.stop()
    figure = record("perception killed: pusher stopped", stopped_s, PERCEPTION_KILL_STOP_BOUND_S)
    assert result.status == "aborted" and "perception" in result.reason, result
    assert figure.within, figure
