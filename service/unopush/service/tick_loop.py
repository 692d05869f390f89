"""The tick loop of a goal: pace ticks, fetch the tick's pose and pusher position, run the core's
tick in a worker thread, send the pusher path, record and publish feedback.

One :class:`TickLoop` drives every phase of a goal (the ``Explorer`` of a ``learn`` goal, then the
``Tracker``); its counters and timing series cover the whole goal.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable
from typing import TypeVar

import numpy as np

from unopush.core.gp import PushModels
from unopush.core.session import Explorer, TickInput, TickOutput, Tracker
from unopush.core.workspace import clamp_to_workspace
from unopush.errors import SafetyStop
from unopush.protocol import EeState, GoalFeedback, ObjectPose
from unopush.service.command_pipeline import CommandPipeline
from unopush.service.context import GoalContext
from unopush.service.pose_dropout import PoseDropout
from unopush.service.records import RunRecord
from unopush.service.reoptimiser import Reoptimiser
from unopush.service.ticker import Tick, Ticker
from unopush.service.timing import TimingSeries

log = logging.getLogger(__name__)

# a pusher this far above the endpoint's push height (m) is lifted
LIFTED_TOL_M = 0.002
# a lockstep tick's wait for its pose checks for lost peers this often (wall s)
PEER_CHECK_S = 0.05

T = TypeVar("T")


class TickLoop:
    def __init__(self, ctx: GoalContext, goal_id: str, record: RunRecord, kernel_precision: str,
                 stop_reason: Callable[[], str | None], travel_speed_mps: float | None = None):
        self.ctx = ctx
        # the goal's travel speed (capped at the endpoint's limit), for the back-off
        self.travel_speed_mps = travel_speed_mps or ctx.config.controller.execution.travel_speed_mps
        self.goal_id = goal_id
        self.record = record
        self.kernel_precision = kernel_precision  # what the MPC is configured to run its rollouts in
        self.stop_reason = stop_reason            # why the goal must stop now, checked before every tick
        self.commands = CommandPipeline(ctx.endpoint)
        self.ticks = 0
        self.first_tick_s: float | None = None    # time of the goal's first tick (sim time in lockstep)
        self.last_tick_s: float | None = None
        self._lockstep = False
        self.pose_source = ""
        self.compute_ms = TimingSeries()
        self.pose_age_ms = TimingSeries()
        self.rollout_precision: str | None = None  # what the MPC's rollouts run in (float32 check)
        self._error_sum_m = 0.0  # running MAE for feedback (distance to the reference per tracking tick)
        self._error_n = 0
        loop_cfg = ctx.config.loop
        self.dropout = PoseDropout(loop_cfg.pose_hold_ticks, loop_cfg.pose_backoff_ticks, loop_cfg.pose_backoff_m,
                                   loop_cfg.occlusion_radius_m)

    @property
    def lockstep_elapsed_s(self) -> float | None:
        """Sim time (s) since the goal's first lockstep tick; None before it or on the wall clock."""
        if self.first_tick_s is None or self.last_tick_s is None or not self._lockstep:
            return None
        return self.last_tick_s - self.first_tick_s

    async def drive(self, stepper: Explorer | Tracker, ticker: Ticker, phase: str,
                    reoptimiser: Reoptimiser | None = None) -> None:
        """Tick ``stepper`` until it is done; its failure, a stop reason or a safety rule raises
        ``SafetyStop``. ``phase`` ("exploring" or "tracking") is the goal state the feedback reports."""
        ticker.restart()
        try:
            await self._drive(stepper, ticker, phase, reoptimiser)
        finally:
            self.commands.forget()

    async def _drive(self, stepper: Explorer | Tracker, ticker: Ticker, phase: str,
                     reoptimiser: Reoptimiser | None) -> None:
        ctx = self.ctx
        while True:
            reason = self.stop_reason()
            if reason:
                raise SafetyStop(reason)
            tick = await ticker.next()
            self._note_time(tick)
            try:
                pose, fresh = await self._tick_pose(tick)
                ee = await self._tick_state(tick)
                if ee is None:
                    raise SafetyStop("no end-effector state from the endpoint")
                self.record.log("/ee_state", ee)
                pusher = np.array(ee.position[:2])
                if not fresh and self._blind_tick(stepper, pose, pusher) != "hold":
                    await self._back_off(tick)
                    self.ticks += 1
                    continue
                self.pose_source = pose.source
                self.pose_age_ms.add(max(0.0, (time.time() - pose.publish_wall_s) * 1e3))
                inp = TickInput(object_pose=np.array([pose.x, pose.y, pose.theta]), pusher_xy=pusher,
                                time_s=tick.time_s)
                adopt = None if reoptimiser is None else await reoptimiser.take(self.ticks, tick.lockstep)
                t0 = time.perf_counter()
                out: TickOutput = await asyncio.to_thread(self._tick_in_thread, stepper, inp, adopt)
                self.compute_ms.add((time.perf_counter() - t0) * 1e3)
                if len(out.path) and out.speed_mps > 0:  # a zero-speed path means "hold": send nothing
                    path = self._descend_first(np.asarray(out.path, dtype=float), ee)
                    path = clamp_to_workspace(path, ctx.endpoint.workspace)
                    await self.commands.path(path.tolist(), out.speed_mps, tick.index, tick.lockstep)
            finally:
                ticker.done(tick)
            self.ticks += 1
            self._feedback(tick, pose, out, phase)
            if reoptimiser is not None and isinstance(stepper, Tracker):
                reoptimiser.maybe_start(stepper, self.ticks)
            if out.failure:
                raise SafetyStop(out.failure)
            if out.done:
                return

    def _descend_first(self, path: np.ndarray, ee: EeState) -> np.ndarray:
        """``path``, led by the pusher's own xy while it is lifted (after a reset or a retract): the endpoint
        travels a lifted pusher to the path's first point before it descends, and each tick's path begins
        a few mm ahead, so without this the pusher would follow the executor's paths lifted, over the
        object, until a pause let it descend (a knocked object's first controls all missed)."""
        info = self.ctx.endpoint.info
        if info is None or ee.position[2] <= info.push_height_m + LIFTED_TOL_M:
            return path
        return np.vstack([np.asarray(ee.position[:2], dtype=float)[None], path])

    def _note_time(self, tick: Tick) -> None:
        self._lockstep = tick.lockstep
        if self.first_tick_s is None:
            self.first_tick_s = tick.time_s
        self.last_tick_s = tick.time_s

    async def _tick_pose(self, tick: Tick) -> tuple[ObjectPose, bool]:
        """The tick's pose and whether it is fresh; in lockstep the last pose (not fresh) when the tick's
        did not come, so the caller can bridge the dropout (``pose_dropout``)."""
        loop_cfg = self.ctx.config.loop
        poses = self.ctx.poses
        if tick.lockstep:
            pose = await self._wait_watching_peers(
                lambda: poses.wait_for(lambda p: p.stamp_s >= tick.time_s - 1e-6 and p.quality.ok, PEER_CHECK_S),
                loop_cfg.lockstep_pose_wait_s)
            if pose is not None:
                self.dropout.seen()
                return pose, True
            if poses.value is None:
                raise SafetyStop("no pose for this lockstep tick and none before (perception or sim stalled)")
            return poses.value, False
        current = poses.current
        if current is None or current.age_s > loop_cfg.pose_stale_s:
            age = "never" if current is None else f"{current.age_s:.2f} s ago"
            raise SafetyStop(f"object poses stale: last pose {age} (bound {loop_cfg.pose_stale_s} s)")
        return current.value, True

    async def _wait_watching_peers(self, wait_slice: Callable[[], Awaitable[T | None]], timeout_s: float) -> T | None:
        """``wait_slice()`` (a wait of at most PEER_CHECK_S) again until it gives a value or ``timeout_s`` is
        over, checking the stop reason between slices: a lockstep tick waits up to seconds for its pose,
        and a peer that died meanwhile (the sidecar killed) must stop the pusher at once, not after that."""
        deadline = time.monotonic() + timeout_s
        while True:
            value = await wait_slice()
            if value is not None:
                return value
            reason = self.stop_reason()
            if reason:
                raise SafetyStop(reason)
            if time.monotonic() >= deadline:
                return None

    def _blind_tick(self, stepper: Explorer | Tracker, last: ObjectPose, pusher: np.ndarray) -> str:
        """A lockstep tick without its pose: hold (tick on with the last pose), back off (the current
        control is abandoned), or abort with the dropout's reason."""
        action = self.dropout.miss(pusher, (last.x, last.y))
        if action == "abort":
            raise SafetyStop(self.dropout.reason())
        if action == "back_off" and self.dropout.missed == self.dropout.hold_ticks + 1:
            stepper.interrupt()
            log.info("goal %s: no pose for %d ticks, backing the pusher off", self.goal_id, self.dropout.missed)
        return action

    async def _back_off(self, tick: Tick) -> None:
        """Send the pusher to the dropout's back-off point (again every tick: the endpoint's command timeout)."""
        ctx = self.ctx
        target = clamp_to_workspace(self.dropout.target[None], ctx.endpoint.workspace)
        await ctx.endpoint.command("path", target.tolist(), self.travel_speed_mps, tick.index)

    async def _tick_state(self, tick: Tick) -> EeState | None:
        """The end-effector state of this tick. In lockstep the sim publishes it just before the
        clock, but on another key, so it may arrive after the clock: wait for it (else a tick would
        sometimes see the previous state and runs would not repeat); fall back to the newest."""
        state = self.ctx.endpoint.state
        if tick.lockstep:
            wait_s = self.ctx.config.loop.lockstep_pose_wait_s
            ee = await state.wait_for(lambda s: s.stamp_s >= tick.time_s - 1e-6, wait_s)
            if ee is not None:
                return ee
        return state.value

    def _tick_in_thread(self, stepper: Explorer | Tracker, inp: TickInput, adopt: PushModels | None) -> TickOutput:
        """One core tick (worker thread); a tracker first adopts the re-optimised models handed in,
        refitted on its current data set."""
        if adopt is not None:
            stepper.models = adopt.refit(stepper.dataset)
        out = stepper.tick(inp)
        if isinstance(stepper, Tracker):
            self._note_precision(stepper.models)
        return out

    def _note_precision(self, models) -> None:
        """Track the rollout precision (a float32 check that fails makes the MPC run in float64
        until a refit passes it again) and log the changes."""
        precision = self.kernel_precision
        if precision == "float32" and hasattr(models, "rollout_kernels"):
            kern = models.rollout_kernels("float32")
            precision = str(kern.dtype)
            if precision == "float64" and self.rollout_precision != "float64":
                log.warning("goal %s: the models fail the float32 check; MPC rollouts run in float64", self.goal_id)
        self.rollout_precision = precision

    def _feedback(self, tick: Tick, pose: ObjectPose, out: TickOutput, phase: str) -> None:
        if phase == "tracking":
            self.record.actual_xy.append((pose.x, pose.y))
            self._error_sum_m += float(out.error_m)
            self._error_n += 1
        self.record.log("/object_pose", pose)
        command = {"tick": tick.index, "path": np.asarray(out.path).round(5).tolist(),
                   "speed_mps": out.speed_mps, "phase": out.phase, "step": out.step}
        if out.plan is not None:
            command["plan"] = out.plan.to_json()
        self.record.log("/command", command)
        fb = GoalFeedback(goal_id=self.goal_id, state=phase, tick=tick.index, pushes=out.pushes_done,
                          progress=float(out.progress), error_mm=float(out.error_m) * 1e3,
                          mae_mm=self._error_sum_m / max(self._error_n, 1) * 1e3, pose=[pose.x, pose.y, pose.theta],
                          compute_ms=self.compute_ms.last, tick_late_ms=tick.late_ms)
        self.record.log("/feedback", fb)
        self.ctx.az.put(self.ctx.keys.goal_feedback(self.goal_id), fb.to_bytes())
