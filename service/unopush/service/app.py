"""The control service: goals over Zenoh (ROS 2 action semantics), model store, status, safety.

Goal life cycle: ``goal/send`` accepts or rejects at once; while a goal runs a second one is
rejected with code ``busy`` (no preemption: cancel first); feedback on ``goal/<id>/feedback`` at
loop rate; one result on ``goal/<id>/result`` and from the ``goal/result`` queryable; ``goal/cancel``
stops the pusher and ends the goal ``canceled``; ``goal/status`` lists known goals on change and at
1 Hz.
"""

from __future__ import annotations

import asyncio
import logging
import os
import time
from collections import OrderedDict

import numpy as np

from unopush import __version__
from unopush.errors import ModelError, ProtocolError
from unopush.protocol import (
    TERMINAL_STATES,
    CancelReply,
    CancelRequest,
    ComponentStatus,
    ErrorReply,
    Goal,
    GoalReply,
    GoalStatusList,
    GoalSummary,
    Keys,
    ModelIndex,
    ModelRemoveReply,
    ModelReply,
    ModelRequest,
    ObjectPose,
    ResultRequest,
    clip,
    decode,
)
from unopush.service.config import ServiceConfig
from unopush.service.context import GoalContext, Peers
from unopush.service.endpoint import EndpointClient
from unopush.service.goal_run import SERVICE_SHUTDOWN, GoalRun
from unopush.service.model_store import ModelStore
from unopush.service.references import build_reference, outside_workspace
from unopush.service.ticker import clock_decoder, make_ticker
from unopush.service.timing import RECENT, newest_values, percentile
from unopush.transport.aio import AsyncZenoh

log = logging.getLogger(__name__)
MAX_FINISHED_GOALS = 100  # results kept for goal/result queries
CANCEL_REPLY_WAIT_S = 5.0  # goal/cancel answers once the goals ended, or after this with them as `stopping`
CANCEL_REPEAT_S = 0.5  # a cancel the goal has not handled yet is repeated this often


class ControlService:
    def __init__(self, az: AsyncZenoh, config: ServiceConfig):
        self.az = az
        self.config = config
        self.keys = Keys(config.prefix)
        self.started = time.monotonic()
        self.store = ModelStore(config.store_dir)
        for orphan in self.store.remove_stale_temp_files():
            log.warning("removed %s, the temp file of a save that never finished", orphan)
        self.goals: OrderedDict[str, GoalRun] = OrderedDict()
        self.counters = {"goals_accepted": 0, "goals_rejected": 0, "succeeded": 0, "aborted": 0, "canceled": 0,
                         "reoptimisations": 0, "reoptimise_failures": 0}
        self.peers = Peers()
        self.endpoint = EndpointClient(az, self.keys, config.client_id, config.loop.command_timeout_s)
        self.poses = az.latest(self.keys.object_pose, self._decode_pose)
        self.clock = az.latest(self.keys.clock, clock_decoder) if config.loop.clock == "lockstep" else None
        self.ctx = GoalContext(az=az, keys=self.keys, config=config, endpoint=self.endpoint, poses=self.poses,
                               store=self.store, peers=self.peers, make_ticker=self._ticker, counters=self.counters)

    def _decode_pose(self, raw: bytes) -> ObjectPose:
        pose = decode(ObjectPose, raw)
        if pose.source not in self.config.pose_sources:
            raise ProtocolError(f"pose source {pose.source!r} not accepted", field="source")
        return pose

    def _ticker(self):
        loop = self.config.loop
        return make_ticker(loop.clock, az=self.az, keys=self.keys, client_id=self.config.client_id,
                           rate_hz=loop.rate_hz, clock=self.clock, timeout_s=loop.lockstep_clock_timeout_s,
                           pose_age_s=self._pose_age_s if loop.align_ticks_to_poses else None,
                           pose_offset_s=loop.pose_phase_offset_s)

    def _pose_age_s(self) -> float | None:
        current = self.poses.current
        return None if current is None else current.age_s

    # -- start-up ----------------------------------------------------------------------------------
    def declare(self) -> None:
        az, k = self.az, self.keys
        az.serve(k.goal_send, self.on_send)
        az.serve(k.goal_cancel, self.on_cancel)
        az.serve(k.goal_result_query, self.on_result)
        az.serve(k.status("service"), self.on_status)
        az.serve(k.models_index, self.on_models_index)
        az.serve(k.models_item_all, self.on_model_item)
        az.serve(k.models_remove, self.on_model_remove)
        az.watch_liveliness(k.alive_all, self.on_liveliness)
        az.token(k.alive("service"))

    async def heartbeat(self) -> None:
        while True:
            self.az.put(self.keys.status("service"), self.status().to_bytes())
            self.az.put(self.keys.goal_status, self.goal_status().to_bytes())
            await asyncio.sleep(self.config.heartbeat_s)

    # -- liveliness: a lost peer stops the pusher at once ----------------------------------------------
    def on_liveliness(self, key: str, alive: bool) -> None:
        name = key.rsplit("/", 1)[-1]
        self.peers.alive[name] = alive
        if not alive:
            for run in self.active():
                if name in run.required_peers:
                    run.abort(f"{name} disappeared (liveliness token gone)")
                    asyncio.ensure_future(self.endpoint.stop())

    def active(self) -> list[GoalRun]:
        return [g for g in self.goals.values() if g.state not in TERMINAL_STATES]

    # -- goals ------------------------------------------------------------------------------------------
    def _reject(self, goal_id: str, code: str, reason: str) -> bytes:
        self.counters["goals_rejected"] += 1
        log.info("goal %s rejected (%s): %s", goal_id, code, reason)
        return GoalReply(goal_id=goal_id, accepted=False, code=code, reason=reason).to_bytes()

    def _conflict(self, goal: Goal) -> bytes | None:
        """The rejection of a goal whose id is taken or that would run beside another, else None."""
        if goal.goal_id in self.goals:
            return self._reject(goal.goal_id, "invalid", f"goal id {goal.goal_id!r} already used")
        running = self.active()
        if running:
            return self._reject(goal.goal_id, "busy", f"goal {running[0].goal.goal_id} is running; cancel it first")
        return None

    async def on_send(self, payload: bytes | None) -> bytes:
        try:
            goal = decode(Goal, payload or b"")
        except ProtocolError as exc:
            return self._reject("?", "invalid", str(exc))
        if conflict := self._conflict(goal):
            return conflict
        if goal.models.source == "model":
            exists = await asyncio.to_thread(self.store.exists, goal.models.name)
            if not exists:
                return self._reject(goal.goal_id, "unknown_model", f"no stored model named {goal.models.name!r}")
        if self.peers.alive.get("endpoint") is not True:
            return self._reject(goal.goal_id, "not_ready", "no robot endpoint is alive")
        if self.endpoint.workspace is None:
            await self.endpoint.refresh_status()
        pose = self.poses.value
        if pose is None:
            return self._reject(goal.goal_id, "not_ready", "no object pose received yet")
        if goal.reference is not None:
            try:  # bounded, but up to 20 000 waypoints to resample: not on the event loop
                ref = await asyncio.to_thread(build_reference, goal, np.array([pose.x, pose.y, pose.theta]),
                                              self.endpoint.workspace)
            except (ValueError, ModelError) as exc:
                return self._reject(goal.goal_id, "invalid", clip(f"reference: {exc}"))
            reason = outside_workspace(ref, self.endpoint.workspace, margin_m=0.0)
            if reason:
                return self._reject(goal.goal_id, "out_of_workspace", reason)
        if conflict := self._conflict(goal):  # the awaits above let other goals in: check again
            return conflict
        try:
            run = GoalRun(goal, self.ctx)
        except ProtocolError as exc:
            return self._reject(goal.goal_id, "invalid", str(exc))
        self.goals[goal.goal_id] = run
        while len(self.goals) > MAX_FINISHED_GOALS:
            oldest = next(iter(self.goals))
            if self.goals[oldest].state not in TERMINAL_STATES:
                break
            self.goals.pop(oldest)
        self.counters["goals_accepted"] += 1
        task = run.start()
        task.add_done_callback(lambda _t, r=run: self._finished(r))
        log.info("goal %s accepted", goal.goal_id)
        self.az.put(self.keys.goal_status, self.goal_status().to_bytes())
        return GoalReply(goal_id=goal.goal_id, accepted=True, code="accepted").to_bytes()

    def _finished(self, run: GoalRun) -> None:
        run.settle_unexpected(None if run.task is None or run.task.cancelled() else run.task.exception())
        if run.state in self.counters:
            self.counters[run.state] += 1
        self.az.put(self.keys.goal_status, self.goal_status().to_bytes())

    async def on_cancel(self, payload: bytes | None) -> bytes:
        req = decode(CancelRequest, payload or b'{"schema": 1}')
        targets = self.active() if req.goal_id is None else [
            g for g in self.active() if g.goal.goal_id == req.goal_id]
        if not targets:
            what = "no active goal" if req.goal_id is None else f"goal {req.goal_id!r} is not active"
            return CancelReply(cancelled=[], reason=what).to_bytes()
        waits = [asyncio.ensure_future(r.done.wait()) for r in targets]
        deadline = time.monotonic() + CANCEL_REPLY_WAIT_S
        while (left := deadline - time.monotonic()) > 0:
            for run in targets:
                run.cancel()  # again: a swallowed cancel is repeated, a handled one is left alone
            _, pending = await asyncio.wait(waits, timeout=min(CANCEL_REPEAT_S, left))
            if not pending:
                break
        for w in waits:
            w.cancel()
        ended = [r.goal.goal_id for r in targets if r.done.is_set()]
        stopping = [r.goal.goal_id for r in targets if not r.done.is_set()]
        reason = f"still stopping after {CANCEL_REPLY_WAIT_S:.0f} s: {', '.join(stopping)}" if stopping else ""
        return CancelReply(cancelled=ended, stopping=stopping, reason=clip(reason)).to_bytes()

    async def on_result(self, payload: bytes | None) -> bytes:
        req = decode(ResultRequest, payload or b"")
        run = self.goals.get(req.goal_id)
        if run is None:
            return ErrorReply(error=f"unknown goal {req.goal_id!r}", field="goal_id").to_bytes()
        if req.wait and run.result is None:
            await run.done.wait()
        if run.result is None:
            return GoalSummary(goal_id=run.goal.goal_id, state=run.state, reason="running").model_dump_json(
                by_alias=True).encode()
        return run.result.to_bytes()

    def goal_status(self) -> GoalStatusList:
        return GoalStatusList(goals=[GoalSummary(goal_id=g.goal.goal_id, state=g.state, reason=g.reason)
                                     for g in self.goals.values()])

    # -- status ----------------------------------------------------------------------------------------
    def status(self) -> ComponentStatus:
        runs = self.active()
        # the newest RECENT ticks (the running goal's, then the goals before it): the status runs on the
        # event loop every second, and over 100 kept goals' values it took milliseconds and made ticks late
        goals = list(self.goals.values())
        compute = newest_values([g.loop.compute_ms for g in goals])
        ages = newest_values([g.loop.pose_age_ms for g in goals])
        latency = self.endpoint.recent_latencies(RECENT)
        tickers = [r.ticker for r in runs if r.ticker is not None]
        late = newest_values([t.lateness_ms for t in tickers if t.lateness_ms is not None])
        return ComponentStatus(
            component="service", state="running" if runs else "idle", version=__version__, pid=os.getpid(),
            uptime_s=time.monotonic() - self.started,
            counters={**self.counters, **{f"endpoint_{k}_errors": v for k, v in self.endpoint.errors.items()},
                      "tick_overruns": sum(t.overruns for t in tickers)},
            timing={"tick_compute_ms_p50": percentile(compute, 50), "tick_compute_ms_p99": percentile(compute, 99),
                    "pose_age_ms_p50": percentile(ages, 50), "command_ms_p50": percentile(latency, 50),
                    "tick_lateness_ms_p99": percentile(late, 99), "rss_mb": resident_mb()},
            detail={"active_goal": runs[0].goal.goal_id if runs else None,
                    "rollout_precision": runs[0].rollout_precision if runs else None,
                    "clock": self.config.loop.clock, "peers": dict(self.peers.alive),
                    "pose": None if self.poses.value is None else self.poses.value.to_dict()})

    async def on_status(self, payload: bytes | None) -> bytes:
        return self.status().to_bytes()

    # -- model store --------------------------------------------------------------------------------------
    async def on_models_index(self, payload: bytes | None) -> bytes:
        return ModelIndex(models=await asyncio.to_thread(self.store.list)).to_bytes()

    async def on_model_item(self, payload: bytes | None) -> bytes:
        req = decode(ModelRequest, payload or b"")
        try:
            summary, model = await asyncio.to_thread(self.store.load, req.name)
        except ModelError as exc:
            return ErrorReply(error=str(exc), field="name").to_bytes()
        return ModelReply(summary=summary, model=model).to_bytes()

    async def on_model_remove(self, payload: bytes | None) -> bytes:
        req = decode(ModelRequest, payload or b"")
        removed = await asyncio.to_thread(self.store.remove, req.name)
        return ModelRemoveReply(removed=removed, reason="" if removed else f"no model {req.name!r}").to_bytes()

    # -- shutdown ---------------------------------------------------------------------------------------
    async def shutdown(self) -> None:
        for run in self.active():
            run.cancel(SERVICE_SHUTDOWN)
        pending = [r.task for r in self.goals.values() if r.task is not None and not r.task.done()]
        if pending:
            await asyncio.wait(pending, timeout=5.0)
        await self.endpoint.stop()


def resident_mb() -> float:
    """This process's resident memory (MB, from /proc; 0 where there is none)."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
    except (OSError, ValueError, IndexError):
        return 0.0
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6
