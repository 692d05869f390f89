"""A real stack for service integration tests: in-process router, sim process, service process,
and a client session with helpers to send goals and wait for results."""

from __future__ import annotations

import json
import queue
import time
import uuid
from pathlib import Path

from unopush.protocol import GoalResult, Keys, decode
from unopush.stack.sidecar import find_perception_binary
from unopush.tagmap import shipped_tag_map_path
from unopush.transport.aio import get_blocking
from unopush.transport.session import ZenohConfig, free_tcp_port, open_router, open_session

from tests.support.processes import ManagedProcess, unopush


class ServiceStack:
    def __init__(self, tmp: Path, *, object_name: str = "X", perception: bool = False, lockstep: bool = True):
        self.tmp = tmp
        self.endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
        self.keys = Keys(f"uno/t{uuid.uuid4().hex[:6]}")
        self.object_name = object_name
        self.perception = perception
        self.clock_args = ("--lockstep",) if lockstep else ()
        # without perception the sim skips rendering and publishes its true poses (fast)
        self.sim_args = () if perception else ("--no-camera", "--truth-as-pose")
        self.router = None
        # per-process environment on top of this one ("sim", "perception", "service"), e.g. credentials
        self.process_env: dict[str, dict[str, str]] = {}
        self.sim: ManagedProcess | None = None
        self.sidecar: ManagedProcess | None = None
        self.service: ManagedProcess | None = None
        self.session = None

    @property
    def common(self) -> list[str]:
        return ["--connect", self.endpoint, "--prefix", self.keys.prefix]

    def start_sim(self) -> ManagedProcess:
        mode = "--lockstep" if self.clock_args else "--realtime"
        self.sim = unopush("sim", *self.common, mode, "--object", self.object_name, *self.sim_args,
                           name="sim", env=self.process_env.get("sim")).start()
        return self.sim

    def start_service(self) -> ManagedProcess:
        self.service = unopush("serve", *self.common, *self.clock_args, "--store", str(self.tmp / "models"),
                               "--runs", str(self.tmp / "runs"), name="service",
                               env=self.process_env.get("service")).start()
        return self.service

    def start_router(self) -> None:
        self.router = open_router(self.endpoint)

    def stop_router(self) -> None:
        if self.router is not None:
            self.router.close()

    def client_config(self) -> ZenohConfig:
        """The Zenoh options of the test's own session."""
        return ZenohConfig(connect=self.endpoint)

    def start(self) -> ServiceStack:
        self.start_router()
        self.session = open_session(self.client_config())
        self.start_sim()
        if self.perception:
            sidecar = [str(find_perception_binary()), *self.common, "--tags", str(shipped_tag_map_path())]
            self.sidecar = ManagedProcess(sidecar, name="uno-perception", ready_timeout_s=30,
                                          env=self.process_env.get("perception")).start()
        self.start_service()
        self.wait_ready()
        return self

    def wait_ready(self, timeout_s: float = 60.0) -> dict:
        """Until the service sees an endpoint and an object pose."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            st = self.status("service")
            if st and st["detail"].get("peers", {}).get("endpoint") and st["detail"].get("pose"):
                return st
            time.sleep(0.3)
        raise TimeoutError("service never saw the endpoint and a pose")

    def stop(self) -> None:
        for proc in (self.service, self.sidecar, self.sim):
            if proc is not None:
                proc.stop()
        if self.session is not None:
            self.session.close()
        self.stop_router()

    # -- client helpers -----------------------------------------------------------------------
    def get_json(self, key: str, payload: bytes | None = None, timeout_s: float = 5.0) -> list[dict]:
        return [json.loads(r) for r in get_blocking(self.session, key, payload, timeout_s)]

    def status(self, component: str) -> dict | None:
        replies = self.get_json(self.keys.status(component), timeout_s=2.0)
        return replies[0] if replies else None

    def send(self, goal: dict | bytes) -> dict:
        payload = goal if isinstance(goal, bytes) else json.dumps(goal).encode()
        replies = self.get_json(self.keys.goal_send, payload)
        assert replies, "the service did not answer goal/send"
        return replies[0]

    def results(self, goal_id: str) -> queue.Queue:
        q: queue.Queue = queue.Queue()
        sub = self.session.declare_subscriber(self.keys.goal_result(goal_id),
                                              lambda s: q.put(decode(GoalResult, s.payload.to_bytes())))
        q.subscriber = sub  # keep it alive as long as the queue
        return q

    def wait_result(self, goal_id: str, timeout_s: float) -> GoalResult:
        """The goal's result. A waiting query ends early without a reply when the service's link to the
        router drops for a moment (its queryable goes with it); it is asked again until ``timeout_s``."""
        payload = json.dumps({"schema": 1, "goal_id": goal_id, "wait": True}).encode()
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            replies = get_blocking(self.session, self.keys.goal_result_query, payload, left)
            if replies:
                return decode(GoalResult, replies[0])
            if self.service is not None and not self.service.alive:
                break
            time.sleep(0.5)
        raise AssertionError(f"no result for {goal_id} within {timeout_s} s\n{self.process_report()}")

    def process_report(self) -> str:
        """Each child's state and the tail of its output, for a failing test to show."""
        parts = []
        for proc in (self.service, self.sidecar, self.sim):
            if proc is not None and proc.proc is not None:
                state = "running" if proc.alive else f"exited {proc.proc.returncode}"
                parts.append(f"--- {proc.name}: {state}\n" + "\n".join(list(proc.lines)[-80:]))
        return "\n".join(parts)

    def reset(self, object_name: str | None = None, pose=(-0.02, -0.15, 0.0)) -> None:
        """Put the object (back) where a 0.15 m circle anchored at it lies inside the workspace, and
        wait until the service holds a pose of it there (perception needs a few frames after a jump)."""
        name = object_name or self.object_name
        req = {"schema": 1, "object": name, "pose": list(pose)}
        replies = self.get_json(self.keys.sim_reset, json.dumps(req).encode(), timeout_s=10.0)
        assert replies and replies[0]["ok"], replies
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            seen = (self.status("service") or {}).get("detail", {}).get("pose") or {}
            if seen.get("object") == name and abs(seen["x"] - pose[0]) < 0.003 and abs(seen["y"] - pose[1]) < 0.003:
                return
            time.sleep(0.3)
        raise TimeoutError(f"the service never saw {name} at {pose} after the reset")

    def truth(self) -> dict:
        replies = self.get_json(self.keys.sim_truth, timeout_s=2.0)
        assert replies, "sim did not answer sim/truth"
        return replies[0]

    def ee_state(self) -> dict:
        return self.wait_ee(lambda state: True)

    def wait_ee(self, predicate, timeout_s: float = 30.0) -> dict:
        """The first ``ee/state`` (a dict) from now on that satisfies ``predicate``."""
        q: queue.Queue = queue.Queue()
        sub = self.session.declare_subscriber(self.keys.ee_state, lambda s: q.put(json.loads(s.payload.to_bytes())))
        deadline = time.monotonic() + timeout_s
        try:
            while True:
                state = q.get(timeout=max(0.0, deadline - time.monotonic()))
                if predicate(state):
                    return state
        finally:
            sub.undeclare()


def goal(goal_id: str | None = None, **over) -> dict:
    g = {"schema": 1, "goal_id": goal_id or f"g{uuid.uuid4().hex[:8]}",
         "reference": {"kind": "circle", "radius_m": 0.15}, "models": {"source": "learn", "pushes": 10}}
    g.update(over)
    return g


class AsyncGoalClient:
    """The goal contract from asyncio, through the project's own Zenoh bridge (AsyncZenoh)."""

    def __init__(self, stack: ServiceStack):
        import asyncio

        from unopush.transport.aio import AsyncZenoh

        self.keys = stack.keys
        self.az = AsyncZenoh(stack.session, asyncio.get_running_loop())

    async def query(self, key: str, message: dict | bytes | None = None, timeout_s: float = 5.0) -> dict:
        payload = message if isinstance(message, bytes | type(None)) else json.dumps(message).encode()
        replies = await self.az.get(key, payload, timeout_s)
        assert replies, f"nothing answered on {key}"
        return json.loads(replies[0])

    async def send(self, goal: dict | bytes) -> dict:
        return await self.query(self.keys.goal_send, goal)

    async def cancel(self, goal_id: str | None) -> dict:
        return await self.query(self.keys.goal_cancel, {"schema": 1, "goal_id": goal_id}, timeout_s=10.0)

    async def result(self, goal_id: str, timeout_s: float) -> GoalResult:
        """As ServiceStack.wait_result: asked again after an early end without a reply."""
        import asyncio

        request = json.dumps({"schema": 1, "goal_id": goal_id, "wait": True}).encode()
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            replies = await self.az.get(self.keys.goal_result_query, request, left)
            if replies:
                return decode(GoalResult, replies[0])
            await asyncio.sleep(0.5)
        raise AssertionError(f"no result for {goal_id} within {timeout_s} s")

    def feedback(self, goal_id: str):
        """An asyncio.Queue receiving the goal's feedback messages (dicts)."""
        import asyncio

        q: asyncio.Queue = asyncio.Queue()
        self.az.subscribe(self.keys.goal_feedback(goal_id), lambda s: q.put_nowait(json.loads(s.payload.to_bytes())))
        return q

    def close(self) -> None:
        self.az.close()
