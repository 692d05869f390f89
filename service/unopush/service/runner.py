"""One goal from acceptance to result: learn or load models, then track, at the loop rate.

The algorithm (exploration, MPC, smoothened execution, online update) is the pure core in
``unopush.core.session``; this module is the asyncio shell around it: it paces ticks, fetches the
newest pose and pusher position, runs the core's tick in a worker thread, sends the pusher path to
the endpoint, enforces the safety rules and records everything.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import time
from dataclasses import dataclass, field

import numpy as np

from unopush.core import trajectories
from unopush.core.execution import ExecutionConfig
from unopush.core.gp import PushModels
from unopush.core.mpc import MPCConfig
from unopush.core.session import Explorer, TickInput, TickOutput, Tracker
from unopush.errors import EndpointError, ModelError, SafetyStop, UnoPushError
from unopush.protocol import EeState, Goal, GoalFeedback, GoalResult, Keys, ModelSummary, ObjectPose
from unopush.service.config import ServiceConfig
from unopush.service.endpoint import EndpointClient
from unopush.service.model_store import ModelStore
from unopush.service.records import RunRecord
from unopush.service.references import build_reference, outside_workspace
from unopush.service.ticker import Ticker
from unopush.transport.aio import AsyncZenoh, Latest

log = logging.getLogger(__name__)

# how many consecutive lockstep ticks may come without a fresh pose before the goal aborts
MAX_MISSED_POSES = 5
# at most this many ticks (3 s at 20 Hz) are given to the final retract
RETRACT_TICKS = 60
# re-optimised hyper-parameters are adopted this many ticks after the re-optimisation starts
# (in lockstep the loop waits for it then, so a run does not depend on how fast the fit was)
REOPTIMISE_ADOPT_TICKS = 10


@dataclass
class Peers:
    """Liveliness of the processes a goal depends on (updated from liveliness tokens)."""

    alive: dict[str, bool] = field(default_factory=dict)

    def lost(self, required: tuple[str, ...]) -> str | None:
        for name in required:
            if self.alive.get(name) is False:
                return f"{name} disappeared (liveliness token gone)"
        return None


@dataclass
class GoalContext:
    az: AsyncZenoh
    keys: Keys
    config: ServiceConfig
    endpoint: EndpointClient
    poses: Latest[ObjectPose]
    store: ModelStore
    peers: Peers
    make_ticker: object  # () -> Ticker


# pusher targets are kept this far inside the endpoint's workspace (the endpoint refuses the rest)
WORKSPACE_CLAMP_MARGIN_M = 0.002


def clamp_to_workspace(path: np.ndarray, workspace) -> np.ndarray:
    """Repositioning routes on the virtual circle may leave the workspace near its edges; clamp
    them inside (the endpoint would refuse the whole command) rather than abort the goal."""
    if workspace is None:
        return path
    (x0, x1), (y0, y1) = workspace
    m = WORKSPACE_CLAMP_MARGIN_M
    return np.clip(path, [x0 + m, y0 + m], [x1 - m, y1 - m])


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else 0.0


class GoalRun:
    def __init__(self, goal: Goal, ctx: GoalContext):
        self.goal = goal
        self.ctx = ctx
        self.state = "accepted"
        self.reason = ""
        self.abort_reason: str | None = None
        self.result: GoalResult | None = None
        self.done = asyncio.Event()
        self.record = RunRecord(goal.goal_id, ctx.config.runs_dir / goal.goal_id)
        self.ticks = 0
        self.compute_ms: list[float] = []
        self.pose_age_ms: list[float] = []
        self._error_sum_m = 0.0  # running MAE for feedback (distance to the reference per tracking tick)
        self._error_n = 0
        self._reoptimising: asyncio.Future | None = None
        self._reoptimised = 0
        self._reoptimise_due_tick = 0
        self.reoptimisations = 0
        self.rollout_precision: str | None = None  # what the MPC's rollouts run in (float32 check)
        self.pose_source = ""
        self.started = time.monotonic()
        self.task: asyncio.Task | None = None
        loop = ctx.config.loop
        self.exec_cfg = dataclasses.replace(ExecutionConfig(), speed_mps=goal.speed_mps, tick_s=loop.tick_s,
                                            workspace=ctx.endpoint.workspace)
        self.mpc_cfg = dataclasses.replace(MPCConfig(), horizon=goal.mpc.horizon, samples=goal.mpc.samples,
                                           kernel_precision=loop.rollout_precision)
        self.required_peers = ("endpoint",) + (("perception",) if ctx.peers.alive.get("perception") else ())

    # -- life cycle ------------------------------------------------------------------------------
    def start(self) -> asyncio.Task:
        self.task = asyncio.create_task(self._run(), name=f"goal-{self.goal.goal_id}")
        return self.task

    def abort(self, reason: str) -> None:
        """Called from liveliness callbacks: the running tick loop raises at its next check."""
        if self.abort_reason is None:
            self.abort_reason = reason

    def cancel(self) -> None:
        if self.task is not None and not self.task.done():
            self.task.cancel()

    async def _run(self) -> None:
        ctx, goal = self.ctx, self.goal
        rng = np.random.default_rng(goal.mpc.seed)
        mae_mm = max_mm = None
        status, reason, model_name = "succeeded", "", None
        self.record.log("/goal", goal.to_dict())
        ticker: Ticker = ctx.make_ticker()
        try:
            await ctx.endpoint.acquire()
            models, model_name = await self._models(ticker, rng)
            if goal.reference is not None:
                mae_mm, max_mm = await self._track(ticker, models, rng)
        except asyncio.CancelledError:
            status, reason = "canceled", "canceled by a client"
        except (SafetyStop, EndpointError, ModelError) as exc:
            status, reason = "aborted", str(exc)
        except UnoPushError as exc:
            status, reason = "aborted", f"{type(exc).__name__}: {exc}"
        except Exception as exc:  # a bug must end the goal, not the service
            log.exception("goal %s crashed", goal.goal_id)
            status, reason = "aborted", f"internal error: {type(exc).__name__}: {exc}"
        finally:
            await ctx.endpoint.stop()
            await self._retract(ticker)
            await ctx.endpoint.release()
        self.state = status
        self.reason = reason
        timing = {
            "compute_ms_p50": percentile(self.compute_ms, 50), "compute_ms_p99": percentile(self.compute_ms, 99),
            "pose_age_ms_p50": percentile(self.pose_age_ms, 50),
            "command_ms_p50": percentile(ctx.endpoint.latencies_ms[-max(self.ticks, 1):], 50),
        }
        result = GoalResult(goal_id=goal.goal_id, status=status, reason=reason, mae_mm=mae_mm,
                            max_error_mm=max_mm, steps=self.ticks, duration_s=time.monotonic() - self.started,
                            pose_source=self.pose_source, record=str(self.record.folder), model=model_name,
                            timing=timing)
        try:
            await asyncio.to_thread(self.record.write, result.to_dict())
        except OSError as exc:
            log.error("could not write the run record of %s: %s", goal.goal_id, exc)
            result = result.model_copy(update={"record": None})
        self.result = result
        ctx.az.put(ctx.keys.goal_result(goal.goal_id), result.to_bytes())
        self.done.set()
        log.info("goal %s %s %s mae=%s", goal.goal_id, status, reason, mae_mm)

    async def _retract(self, ticker: Ticker) -> None:
        """Retract the pusher and, in lockstep, keep the clock going until it is up (bounded)."""
        seq = await self.ctx.endpoint.retract()
        if seq is None:
            return
        for _ in range(RETRACT_TICKS):
            try:
                tick = await ticker.next()
            except SafetyStop:  # the simulator is gone: nothing left to wait for
                return
            ticker.done(tick)
            if self.ctx.endpoint.finished(seq):
                return

    # -- phases ----------------------------------------------------------------------------------
    async def _models(self, ticker: Ticker, rng: np.random.Generator) -> tuple[PushModels, str | None]:
        ctx, src = self.ctx, self.goal.models
        if src.source == "model":
            summary, data = await asyncio.to_thread(ctx.store.load, src.name)
            return PushModels.from_dict(data), summary.name
        self.state = "exploring"
        explorer = Explorer(n_pushes=src.pushes, exec_cfg=self.exec_cfg, rng=rng)
        await self._drive(explorer, ticker)
        dataset = explorer.dataset
        models = await asyncio.to_thread(lambda: PushModels().fit(dataset, optimise=True, rng=rng))
        if src.save_as:
            pose = ctx.poses.value
            summary = ModelSummary(name=src.save_as, object=pose.object if pose else "",
                                   created=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                                   pushes=len(dataset), source_goal=self.goal.goal_id)
            meta = {"object": summary.object, "created": summary.created, "pushes": len(dataset),
                    "source_goal": self.goal.goal_id}
            await asyncio.to_thread(ctx.store.save, src.save_as, models.to_dict(metadata=meta), summary)
            return models, src.save_as
        return models, None

    async def _track(self, ticker: Ticker, models: PushModels,
                     rng: np.random.Generator) -> tuple[float, float]:
        ctx = self.ctx
        pose = self._pose_xyt()
        reference = build_reference(self.goal, pose)
        reason = outside_workspace(reference, ctx.endpoint.workspace, margin_m=0.0)
        if reason:
            raise SafetyStop(reason)
        self.record.reference_xy = np.asarray(reference.points)[:, :2]
        self.record.log("/reference", {"points": np.asarray(reference.points).round(5).tolist()})
        self.state = "tracking"
        tracker = Tracker(models=models, reference=reference, mpc_cfg=self.mpc_cfg, exec_cfg=self.exec_cfg,
                          online_update=self.goal.online_update, rng=rng)
        await self._drive(tracker, ticker, reference=reference)
        path = np.asarray(tracker.path)
        if len(path) == 0:
            raise SafetyStop("tracking produced no poses")
        mae_m, max_m = trajectories.tracking_errors(path[:, :2], reference)
        return mae_m * 1e3, max_m * 1e3

    # -- the tick loop ---------------------------------------------------------------------------
    def _pose_xyt(self) -> np.ndarray:
        pose = self.ctx.poses.value
        if pose is None:
            raise SafetyStop("no object pose")
        return np.array([pose.x, pose.y, pose.theta])

    async def _fresh_pose(self, tick, missed: int) -> tuple[ObjectPose, int]:
        loop_cfg = self.ctx.config.loop
        poses = self.ctx.poses
        if tick.lockstep:
            pose = await poses.wait_for(lambda p: p.stamp_s >= tick.time_s - 1e-6 and p.quality.ok,
                                        loop_cfg.lockstep_pose_wait_s)
            if pose is None:
                missed += 1
                if missed > MAX_MISSED_POSES or poses.value is None:
                    raise SafetyStop(f"no pose for {missed} lockstep ticks (perception or sim stalled)")
                return poses.value, missed  # reuse the newest pose for a few ticks
            return pose, 0
        current = poses.current
        if current is None or current.age_s > loop_cfg.pose_stale_s:
            age = "never" if current is None else f"{current.age_s:.2f} s ago"
            raise SafetyStop(f"object poses stale: last pose {age} (bound {loop_cfg.pose_stale_s} s)")
        return current.value, 0

    async def _tick_state(self, tick) -> EeState | None:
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

    async def _drive(self, stepper: Explorer | Tracker, ticker: Ticker,
                     reference: trajectories.Reference | None = None) -> None:
        ctx, goal = self.ctx, self.goal
        missed = 0
        while True:
            lost = self.abort_reason or ctx.peers.lost(self.required_peers)
            if lost:
                raise SafetyStop(lost)
            if time.monotonic() - self.started > goal.max_duration_s:
                raise SafetyStop(f"goal exceeded its max duration of {goal.max_duration_s:.0f} s")
            tick = await ticker.next()
            try:
                pose, missed = await self._fresh_pose(tick, missed)
                ee = await self._tick_state(tick)
                if ee is None:
                    raise SafetyStop("no end-effector state from the endpoint")
                self.pose_source = pose.source
                self.pose_age_ms.append(max(0.0, (time.time() - pose.publish_wall_s) * 1e3))
                inp = TickInput(object_pose=np.array([pose.x, pose.y, pose.theta]),
                                pusher_xy=np.array(ee.position[:2]), time_s=tick.time_s)
                if tick.lockstep and self._reoptimising is not None and self.ticks >= self._reoptimise_due_tick:
                    await asyncio.wait({self._reoptimising})  # lockstep: adopt at a fixed tick, so runs repeat
                t0 = time.perf_counter()
                out: TickOutput = await asyncio.to_thread(self._tick_in_thread, stepper, inp)
                self.compute_ms.append((time.perf_counter() - t0) * 1e3)
                if len(out.path) and out.speed_mps > 0:  # a zero-speed path means "hold": send nothing
                    path = clamp_to_workspace(np.asarray(out.path, dtype=float), ctx.endpoint.workspace)
                    await ctx.endpoint.command("path", path.tolist(), out.speed_mps, tick.index)
            finally:
                ticker.done(tick)
            self.ticks += 1
            self._feedback(tick, pose, out)
            self._maybe_reoptimise(stepper)
            if out.failure:
                raise SafetyStop(out.failure)
            if out.done:
                return

    def _feedback(self, tick, pose: ObjectPose, out: TickOutput) -> None:
        if self.state == "tracking":
            self.record.actual_xy.append((pose.x, pose.y))
            self._error_sum_m += float(out.error_m)
            self._error_n += 1
        self.record.log("/object_pose", pose.to_dict())
        self.record.log("/command", {"tick": tick.index, "path": np.asarray(out.path).round(5).tolist(),
                                     "speed_mps": out.speed_mps, "phase": out.phase})
        fb = GoalFeedback(goal_id=self.goal.goal_id, state=self.state, tick=tick.index, pushes=out.pushes_done,
                          progress=float(out.progress), error_mm=float(out.error_m) * 1e3,
                          mae_mm=self._error_sum_m / max(self._error_n, 1) * 1e3, pose=[pose.x, pose.y, pose.theta],
                          compute_ms=self.compute_ms[-1])
        self.record.log("/feedback", fb.to_dict())
        self.ctx.az.put(self.ctx.keys.goal_feedback(self.goal.goal_id), fb.to_bytes())

    def _maybe_reoptimise(self, stepper) -> None:
        """Every N online updates, re-optimise the GP hyper-parameters on a snapshot in a worker
        thread; the next tick adopts them (the 20 Hz refits keep hyper-parameters fixed)."""
        every = self.ctx.config.loop.reoptimise_every
        if not isinstance(stepper, Tracker) or every <= 0 or not self.goal.online_update:
            return
        due = stepper.pushes_done // every
        if due > self._reoptimised and self._reoptimising is None:
            self._reoptimised = due
            self._reoptimise_due_tick = self.ticks + REOPTIMISE_ADOPT_TICKS
            snapshot, dataset = stepper.models.copy(), stepper.dataset.copy()
            self._reoptimising = asyncio.ensure_future(
                asyncio.to_thread(lambda: snapshot.fit(dataset, optimise=True)))

    def _tick_in_thread(self, stepper, inp: TickInput) -> TickOutput:
        """One core tick (worker thread); adopts freshly re-optimised models first."""
        fut = self._reoptimising
        if (isinstance(stepper, Tracker) and fut is not None and fut.done()
                and self.ticks >= self._reoptimise_due_tick):
            self._reoptimising = None
            if fut.exception() is None:
                stepper.models = fut.result().refit(stepper.dataset)
                self.reoptimisations += 1
        out = stepper.tick(inp)
        if isinstance(stepper, Tracker):
            self._note_precision(stepper.models)
        return out

    def _note_precision(self, models) -> None:
        """Track the rollout precision (a float32 check that fails makes the MPC run in float64
        until a refit passes it again) and log the changes."""
        precision = self.mpc_cfg.kernel_precision
        if precision == "float32" and hasattr(models, "rollout_kernels"):
            kern = models.rollout_kernels("float32")
            precision = str(kern.dtype)
            if precision == "float64" and self.rollout_precision != "float64":
                log.warning("goal %s: the models fail the float32 check; MPC rollouts run in float64",
                            self.goal.goal_id)
        self.rollout_precision = precision
