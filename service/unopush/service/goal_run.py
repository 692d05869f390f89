"""One goal from acceptance to result: models (learn or load), then tracking, then stop and retract.

The algorithm (exploration, MPC, smoothened execution, online update) is the pure core in
``unopush.core.session``; a goal is its asyncio shell: the settings come from
``goal_config.goal_controller``, the models from ``models_phase``, the ticks from ``tick_loop``
(with the ``reoptimiser`` while tracking), and this module holds the life cycle, the safety rules
around it and the result.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time

import numpy as np

from unopush.core import trajectories
from unopush.core.gp import PushModels
from unopush.errors import EndpointError, ModelError, SafetyStop, UnoPushError
from unopush.protocol import Goal, GoalResult, clip
from unopush.service.context import GoalContext
from unopush.service.goal_config import goal_controller
from unopush.service.models_phase import analytic_models, learn_models, load_models
from unopush.service.process_tuning import return_free_heap
from unopush.service.record_metadata import model_provenance
from unopush.service.records import RunRecord, run_folder
from unopush.service.references import build_reference, outside_workspace
from unopush.service.reoptimiser import Reoptimiser
from unopush.service.tick_loop import TickLoop
from unopush.service.ticker import Ticker
from unopush.service.timing import percentile

log = logging.getLogger(__name__)

CANCELED_BY_CLIENT = "canceled by a client"
SERVICE_SHUTDOWN = "canceled: the service is shutting down (SIGINT or SIGTERM)"

# at most this many ticks (3 s at 20 Hz) are given to the final retract
RETRACT_TICKS = 60
UNANSWERED_RELEASE_S = 0.3  # the release's wait after a stop the endpoint did not answer (else 1 s)


def _uncancel() -> None:
    """A cancel was handled (it ends the goal ``canceled``): clear it, so the wind-down's awaits run."""
    task = asyncio.current_task()
    if task is not None:
        task.uncancel()


class GoalRun:
    def __init__(self, goal: Goal, ctx: GoalContext):
        self.goal = goal
        self.ctx = ctx
        self.state = "accepted"
        self.reason = ""
        self.abort_reason: str | None = None
        self.cancel_reason = CANCELED_BY_CLIENT
        self.winding_down = False  # the phases are over: a cancel now would only cut the wind-down short
        self.result: GoalResult | None = None
        self.done = asyncio.Event()
        self.task: asyncio.Task | None = None
        self.started = time.monotonic()
        self.ticker: Ticker | None = None  # the goal's pacing, for the service status (overruns, lateness)
        self.record = RunRecord(goal.goal_id, run_folder(ctx.config.runs_dir, goal.goal_id))
        info = ctx.endpoint.info
        self.controller = goal_controller(goal, ctx.config, ctx.endpoint.workspace,
                                          None if info is None else info.speed_limit_mps)
        self.required_peers = ("endpoint",) + (("perception",) if ctx.peers.alive.get("perception") else ())
        self.loop = TickLoop(ctx, goal.goal_id, self.record, self.controller.config.mpc.kernel_precision,
                             stop_reason=self._stop_reason,
                             travel_speed_mps=self.controller.config.execution.travel_speed_mps)
        every = ctx.config.loop.reoptimise_every if goal.online_update else 0
        self.reoptimiser = Reoptimiser(every, goal.goal_id, ctx.counters)

    @property
    def rollout_precision(self) -> str | None:
        return self.loop.rollout_precision

    # -- life cycle ------------------------------------------------------------------------------
    def start(self) -> asyncio.Task:
        self.task = asyncio.create_task(self._run(), name=f"goal-{self.goal.goal_id}")
        return self.task

    def abort(self, reason: str) -> None:
        """Called from liveliness callbacks: the running tick loop raises at its next check."""
        if self.abort_reason is None:
            self.abort_reason = reason

    def cancel(self, reason: str = CANCELED_BY_CLIENT) -> None:
        """Cancel the goal's task; ``reason`` becomes the ``canceled`` result's reason (the service's
        own shutdown says so instead of blaming a client). Calling it again before the goal handled the
        cancel repeats it (Python 3.11's ``asyncio.wait_for`` can swallow one that meets a result); in the
        wind-down it does nothing, so it never cuts the retract short."""
        if self.task is not None and not self.task.done() and not self.winding_down:
            self.cancel_reason = reason
            self.task.cancel()

    def _stop_reason(self) -> str | None:
        lost = self.abort_reason or self.ctx.peers.lost(self.required_peers)
        if lost:
            return lost
        # lockstep: sim time, so whether a run finishes does not depend on the machine's load
        sim_s = self.loop.lockstep_elapsed_s
        elapsed_s = time.monotonic() - self.started if sim_s is None else sim_s
        if elapsed_s > self.goal.max_duration_s:
            clock = "wall-clock" if sim_s is None else "sim"
            return f"goal exceeded its max duration of {self.goal.max_duration_s:.0f} s ({clock} time)"
        return None

    async def _run(self) -> None:
        """The goal from start to result. Nothing ends the task before the result is out: a failure in
        any phase (even before the first command) ends the goal ``aborted`` with a reason, a cancel
        ``canceled``, and the wind-down never raises, so the service is never left busy."""
        try:
            ticker, outcome = await self._attempt()
            self.winding_down = True
            await self._wind_down(ticker)
            await self._publish(*outcome)
        except BaseException as exc:  # a cancel during the record write, or a bug: the goal still ends
            if not self.done.is_set():
                self.settle_unexpected(exc)
            raise

    async def _attempt(self) -> tuple[Ticker | None, tuple]:
        """Run the goal's phases; every exception becomes the outcome (status, reason, MAE, max error, model)."""
        ctx, goal = self.ctx, self.goal
        mae_mm = max_mm = model_name = ticker = None
        try:
            rng = self.controller.rng()
            self.record.begin(goal, ctx, self.controller)
            ticker = self.ticker = ctx.make_ticker()
            await ctx.endpoint.acquire()
            models, model_name = await self._models(ticker, rng)
            self.record.metadata("model", model_provenance(goal.models, model_name, models))
            if goal.reference is not None:
                mae_mm, max_mm = await self._track(ticker, models, rng)
            status, reason = "succeeded", ""
        except asyncio.CancelledError:
            status, reason = "canceled", self.cancel_reason
            _uncancel()
        except (SafetyStop, EndpointError, ModelError) as exc:
            status, reason = "aborted", str(exc)
        except UnoPushError as exc:
            status, reason = "aborted", f"{type(exc).__name__}: {exc}"
        except Exception as exc:  # a bug must end the goal, not the service
            log.exception("goal %s crashed", goal.goal_id)
            status, reason = "aborted", f"internal error: {type(exc).__name__}: {exc}"
        return ticker, (status, reason, mae_mm, max_mm, model_name)

    async def _wind_down(self, ticker: Ticker | None) -> None:
        """Stop, retract and release, each best effort: a failure or a second cancel here is logged and
        the wind-down goes on, so the result is always published. An endpoint that did not answer the
        stop (frozen, gone) gets no retract and a short release wait: it would answer neither, and the
        result would wait out their timeouts; the release is still tried, as the lease must not
        outlive the goal."""
        endpoint = self.ctx.endpoint
        if await self._best_effort("stop", endpoint.stop) is False:
            log.warning("goal %s: the endpoint did not answer the stop; no retract", self.goal.goal_id)
            await self._best_effort("release", lambda: endpoint.release(timeout_s=UNANSWERED_RELEASE_S))
            return
        await self._best_effort("retract", lambda: self._retract(ticker))
        await self._best_effort("release", endpoint.release)

    async def _best_effort(self, what: str, step):
        """``await step()``; its value, or None after a logged failure or an ignored cancel."""
        try:
            return await step()
        except asyncio.CancelledError:
            log.warning("goal %s: cancel during the %s of the wind-down ignored", self.goal.goal_id, what)
            _uncancel()
        except Exception:  # noqa: BLE001 - the wind-down must reach the result
            log.exception("goal %s: %s failed during the wind-down", self.goal.goal_id, what)
        return None

    def _result(self, status: str, reason: str, mae_mm: float | None, max_mm: float | None,
                model_name: str | None) -> GoalResult:
        """The goal's result; values that would not validate (a huge reason, NaN) are cut or dropped."""
        def finite(v: float | None) -> float | None:
            return v if v is not None and math.isfinite(v) else None

        return GoalResult(goal_id=self.goal.goal_id, status=status, reason=clip(reason), mae_mm=finite(mae_mm),
                          max_error_mm=finite(max_mm), steps=self.loop.ticks,
                          duration_s=time.monotonic() - self.started, pose_source=clip(self.loop.pose_source),
                          record=str(self.record.folder), model=model_name,
                          timing={k: v for k, v in self._timing().items() if math.isfinite(v)})

    def _timing(self) -> dict[str, float]:
        loop = self.loop
        timing = {
            "compute_ms_p50": loop.compute_ms.percentile(50), "compute_ms_p99": loop.compute_ms.percentile(99),
            "pose_age_ms_p50": loop.pose_age_ms.percentile(50),
            "command_ms_p50": percentile(self.ctx.endpoint.recent_latencies(max(loop.ticks, 1)), 50),
        }
        late = None if self.ticker is None else self.ticker.lateness_ms
        if late is not None and late.count:  # the wall clock only
            timing.update(tick_lateness_ms_p50=late.percentile(50), tick_lateness_ms_p99=late.percentile(99),
                          tick_lateness_ms_max=late.max, tick_overruns=float(self.ticker.overruns))
        return timing

    async def _publish(self, status: str, reason: str, mae_mm: float | None, max_mm: float | None,
                       model_name: str | None) -> None:
        """Write the run record, then publish the result (without a record when it could not be written)."""
        self.state = status
        self.reason = reason
        result = self._result(status, reason, mae_mm, max_mm, model_name)
        try:
            await asyncio.to_thread(self.record.write, result.to_dict())
        except Exception as exc:  # noqa: BLE001 - OSError, or a plotting failure: the result goes out anyway
            log.error("could not write the run record of %s: %s", self.goal.goal_id, exc)
            result = result.model_copy(update={"record": None})
        self._settle(result)
        # the record's collection and release freed the goal's garbage: hand its pages back (not awaited,
        # so neither the result nor a cancel waits for it)
        asyncio.get_running_loop().run_in_executor(None, return_free_heap)
        log.info("goal %s %s %s mae=%s", self.goal.goal_id, status, reason, mae_mm)

    def settle_unexpected(self, exc: BaseException | None) -> None:
        """End a goal whose task ended without a result (cancelled before it ran, or a bug): ``canceled``
        or ``aborted`` with the reason, published; no record is written."""
        if self.done.is_set():
            return
        if isinstance(exc, asyncio.CancelledError) or exc is None:
            status, reason = "canceled", self.cancel_reason
        else:
            log.error("goal %s ended without a result: %r", self.goal.goal_id, exc)
            status, reason = "aborted", clip(f"internal error: {type(exc).__name__}: {exc}")
        self.state, self.reason = status, reason
        self._settle(GoalResult(goal_id=self.goal.goal_id, status=status, reason=reason, steps=self.loop.ticks,
                                duration_s=time.monotonic() - self.started))

    def _settle(self, result: GoalResult) -> None:
        """Make ``result`` the goal's end (never raises): kept for queries, published, memory released."""
        self.result = result
        self.record.release()  # a finished goal keeps its result, not its thousands of record messages
        for series in (self.loop.compute_ms, self.loop.pose_age_ms,
                       None if self.ticker is None else self.ticker.lateness_ms):
            if series is not None:
                series.release()  # nor the reservoirs its percentiles came from (192 KB a goal)
        try:
            self.ctx.az.put(self.ctx.keys.goal_result(self.goal.goal_id), result.to_bytes())
        except Exception:  # noqa: BLE001 - a closing session: the goal/result queryable still has it
            log.exception("could not publish the result of goal %s", self.goal.goal_id)
        self.done.set()

    async def _retract(self, ticker: Ticker | None) -> None:
        """Retract the pusher and, in lockstep, keep the clock going until it is up (bounded)."""
        seq = await self.ctx.endpoint.retract()
        if seq is None or ticker is None:
            return
        ticker.restart()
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
        src = self.goal.models
        if src.source == "model":
            return await load_models(self.ctx.store, src.name)
        if src.source == "analytic":
            return await analytic_models(src, self.ctx, self.controller)
        self.state = "exploring"
        return await learn_models(self.goal, self.ctx, self.controller, self.loop, ticker, rng)

    async def _track(self, ticker: Ticker, models: PushModels, rng: np.random.Generator) -> tuple[float, float]:
        ctx = self.ctx
        reference = await asyncio.to_thread(build_reference, self.goal, self._pose_xyt(), ctx.endpoint.workspace)
        reason = outside_workspace(reference, ctx.endpoint.workspace, margin_m=0.0)
        if reason:
            raise SafetyStop(reason)
        self.record.reference_xy = np.asarray(reference.points)[:, :2]
        self.record.workspace = ctx.endpoint.workspace  # its outline in the run plot
        self.record.log("/reference", {"points": np.asarray(reference.points).round(5).tolist()})
        self.state = "tracking"
        tracker = self.controller.tracker(models, reference, self.goal.online_update, rng)
        try:
            await self.loop.drive(tracker, ticker, phase="tracking", reoptimiser=self.reoptimiser)
        finally:
            self.reoptimiser.close()
        path = np.asarray(tracker.path)
        if len(path) == 0:
            raise SafetyStop("tracking produced no poses")
        mae_m, max_m = trajectories.tracking_errors(path[:, :2], reference)
        return mae_m * 1e3, max_m * 1e3

    def _pose_xyt(self) -> np.ndarray:
        pose = self.ctx.poses.value
        if pose is None:
            raise SafetyStop("no object pose")
        return np.array([pose.x, pose.y, pose.theta])
