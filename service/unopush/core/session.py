"""Per-tick sessions run by the 20 Hz loop: ``Explorer`` (Alg. 2) and ``Tracker`` (Alg. 1).

Both are pure: ``tick(TickInput) -> TickOutput`` with no I/O; randomness from the Generator given.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from unopush.core.dataset import PushDataset
from unopush.core.execution import ExecStep, ExecutionConfig, PushExecutor, PushOutcome
from unopush.core.mpc import MPCConfig
from unopush.core.mpc_reference import PreparedReference
from unopush.core.plan_note import PlanNote
from unopush.core.planner import SamplingPlanner
from unopush.core.progress import Progress
from unopush.core.trajectories import Reference


@dataclass
class TickInput:
    """Latest observation: object pose (3,) (m, m, rad), pusher position (2,) (m), time (s)."""

    object_pose: np.ndarray
    pusher_xy: np.ndarray
    time_s: float = 0.0


@dataclass
class TickOutput:
    """Pusher command for the next tick and the session's state."""

    path: np.ndarray
    speed_mps: float
    phase: str  # "exploring" | "tracking" | "done" | "failed"
    done: bool
    failure: str | None
    pushes_done: int
    progress: float  # 0..1
    error_m: float  # distance of the object to the reference (0 while exploring)
    control: np.ndarray | None
    # the executor's phase this tick ("reposition", "hop", "approach", "push", "done"; "" when none
    # ran): in the run record, to tell where a run's ticks went
    step: str = ""
    # the MPC's choice when this tick planned a new control, else None: in the run record, to tell
    # which controls preceded a divergence
    plan: PlanNote | None = None


def _hold(pusher) -> np.ndarray:
    return np.asarray(pusher, dtype=float)[None].copy()


class Explorer:
    """Alg. 2: ``n_pushes`` random controls a ~ U[0, 2 pi), b ~ U[-beta_max, beta_max] (rad),
    each executed normally; pushes that never touch the object are retried, not recorded."""

    def __init__(self, n_pushes: int = 10, exec_cfg: ExecutionConfig | None = None,
                 rng: np.random.Generator | None = None, beta_max_rad: float = 0.2,
                 max_misses: int = 10, epsilon: float = 0.05):
        self.n_pushes = int(n_pushes)
        self.exec = PushExecutor(exec_cfg)
        self.rng = rng if rng is not None else np.random.default_rng()
        self.beta_max = beta_max_rad
        self.max_misses = max_misses
        self.dataset = PushDataset(epsilon)
        self.misses = 0
        self.outcomes: list[PushOutcome] = []
        self._state = "exploring"
        self._failure: str | None = None

    def _out(self, step: ExecStep | None, pusher) -> TickOutput:
        done = self._state == "done"
        path = step.path if step is not None else _hold(pusher)
        speed = step.speed_mps if step is not None else 0.0
        return TickOutput(path, speed, self._state, done, self._failure, len(self.dataset),
                          len(self.dataset) / max(self.n_pushes, 1), 0.0,
                          None if self.exec.u is None else self.exec.u.copy(), "" if step is None else step.phase)

    def interrupt(self) -> None:
        """Abandon the current push (the caller moved the pusher away); the next one is drawn afresh."""
        self.exec.abandon()

    def tick(self, inp: TickInput) -> TickOutput:
        if self._state != "exploring":
            return self._out(None, inp.pusher_xy)
        step = self.exec.tick(inp.object_pose, inp.pusher_xy) if self.exec.busy else None
        if step is not None and step.finished is not None:
            o = step.finished
            self.outcomes.append(o)
            if o.touched:
                self.dataset.append(o.u, o.motion)
                self.misses = 0
            else:
                self.misses += 1
                if self.misses >= self.max_misses:
                    self._state, self._failure = "failed", f"no contact for {self.misses} pushes"
                    return self._out(None, inp.pusher_xy)
        if len(self.dataset) >= self.n_pushes:
            self._state = "done"
            return self._out(None, inp.pusher_xy)
        if not self.exec.busy:
            u = np.array([self.rng.uniform(0.0, 2 * np.pi), self.rng.uniform(-self.beta_max, self.beta_max)])
            self.exec.start(u, inp.object_pose, inp.pusher_xy, None)
            step = self.exec.tick(inp.object_pose, inp.pusher_xy)
        return self._out(step, inp.pusher_xy)


@dataclass(frozen=True)
class TrackerConfig:
    """Termination, recovery and online update of the tracking session (docs/algorithm.md, "Sessions").

    A deviation is corrected, never a reason to stop: the tracker aborts only when the object's
    centre leaves the workspace (the pusher cannot get behind it any more), when it made no progress
    for ``no_progress_s`` of loop time (ticks x ``ExecutionConfig.tick_s``, so lockstep runs repeat),
    or after ``max_ticks``. The goal tolerance delta (m, position to the last waypoint) is checked only
    within ``goal_window`` waypoints of the end because references may be closed. The progress window
    is ``MPCConfig.window``."""

    goal_tolerance_m: float = 0.004
    goal_window: int = 3
    max_ticks: int = 20000
    # no progress: neither a progress index beyond the one of the last progress, nor an error (m) at
    # least progress_error_m below the lowest since then, for no_progress_s (s of loop time); twice the
    # longest such stretch of a completed sim study run (29.6 s, docs/algorithm.md)
    no_progress_s: float = 60.0
    progress_error_m: float = 0.002
    # re-anchoring: with an error (m) above reanchor_error_m the nearest waypoint is also searched up to
    # reanchor_back waypoints behind the progress index; the index moves back to it if that is at least
    # progress_error_m nearer than the reference ahead (an object knocked back retraces the path)
    reanchor_error_m: float = 0.02
    reanchor_back: int = 30
    # empty pushes: a control that never touched the object, or whose push moved it less than
    # empty_translation_m and empty_rotation_rad (a pusher working beside the object, a noise onset),
    # is not data; after max_empty_pushes of them in a row the next control re-approaches from the
    # virtual circle (contact radius forgotten, normal execution with a reposition)
    max_empty_pushes: int = 5
    empty_translation_m: float = 0.001
    empty_rotation_rad: float = 0.01
    # disturbances: a push that moved the object more than max_sample_motion_m (m) is not data; an object
    # that jumps more than jump_m (m) between two ticks (pushing moves it ~2.5 mm) was knocked: the
    # current control, planned for where it was, is abandoned
    max_sample_motion_m: float = 0.015
    jump_m: float = 0.01
    # run-away recovery (deviation, docs/algorithm.md): when the error at the end of a push exceeds
    # recovery_error_m and grew over the last recovery_growth pushes (or exceeds recovery_hard_m),
    # the next recovery_controls controls are chosen and executed without the smoothness
    # constraints (no u_prev: no max_change clip, no switch cost, no previous-control candidate,
    # normal execution with a reposition). 0 controls disables it.
    recovery_error_m: float = 0.005
    recovery_growth: int = 2
    recovery_hard_m: float = 0.010
    recovery_controls: int = 3
    # epsilon of Alg. 3 for the online update (rad); None keeps the data set's own (0.05)
    update_epsilon: float | None = 0.15
    # forgetting of transferred samples (deviation): after forget_after own pushes, a new sample also
    # removes the transferred samples within forget_radius (rad) of its control; 0 disables
    forget_after: int = 20
    forget_radius: float = 0.3
    # large-error target (deviation): while the error exceeds far_error_m the MPC aims at
    # Y_{j*+far_lookahead} instead of MPCConfig.lookahead; 0 disables
    far_lookahead: int = 0
    far_error_m: float = 0.005


class Tracker:
    """Alg. 1: MPC -> (smoothened) execution -> online update, once per completed control.

    ``models`` must offer ``forward``, ``inverse`` and ``refit(dataset)``; ``dataset`` defaults to
    the models' own. After each touched push with ``online_update`` the sample is added with the
    epsilon rule and the models are refitted with fixed hyper-parameters; re-optimising them is
    left to the caller (``tracker.models.fit(tracker.dataset)``), off the loop. Deviations are
    corrected, not aborted on (``TrackerConfig``; progress and re-anchoring in ``core.progress``).
    """

    def __init__(self, models, reference: Reference | np.ndarray, mpc_cfg: MPCConfig | None = None,
                 exec_cfg: ExecutionConfig | None = None, online_update: bool = True,
                 rng: np.random.Generator | None = None, dataset: PushDataset | None = None,
                 cfg: TrackerConfig | None = None):
        self.models = models
        self.reference = reference if isinstance(reference, Reference) else Reference(np.asarray(reference, float))
        self.ref = self.reference.points
        self.mpc_cfg = mpc_cfg or MPCConfig()
        self.exec = PushExecutor(exec_cfg)
        self.online_update = online_update
        self.rng = rng if rng is not None else np.random.default_rng()
        self.dataset = dataset if dataset is not None else models.dataset.copy()
        self.cfg = cfg or TrackerConfig()
        prepared = PreparedReference(self.ref)
        sigma = self.exec.cfg.sigma
        self._planner = SamplingPlanner(prepared, self.mpc_cfg, sigma)
        far_cfg = replace(self.mpc_cfg, lookahead=max(int(self.cfg.far_lookahead), 0))
        self._far_planner = SamplingPlanner(prepared, far_cfg, sigma)  # planners keep their buffers across ticks
        if self.cfg.update_epsilon is not None:
            self.dataset.epsilon = float(self.cfg.update_epsilon)
        self.dataset.mark_transferred()
        c = self.cfg
        self.progress = Progress(self.ref, self.mpc_cfg.window, self.mpc_cfg.angle_weight,
                                 reanchor_error_m=c.reanchor_error_m, reanchor_back=c.reanchor_back,
                                 progress_error_m=c.progress_error_m)
        self.pushes_done = 0
        self.empty_pushes = 0  # in a row: missed, or pushed without moving the object
        self.ticks = 0
        self.path: list[np.ndarray] = []
        self.outcomes: list[PushOutcome] = []
        self.last_u: np.ndarray | None = None
        self.state = "tracking"
        self.failure: str | None = None
        self.mpc_result = None
        self._push_errors: list[float] = []  # error (m) at the end of each touched push
        self._relax = 0  # controls left to choose without the smoothness constraints
        self._planned_relaxed = False  # the last control was chosen without u_prev
        self.recoveries = 0
        self.reapproaches = 0   # re-approaches from the virtual circle after empty pushes
        self.disturbances = 0   # pushes whose motion was too large to be data
        self.interruptions = 0  # controls abandoned from outside (the loop backing off while blind)

    @property
    def progress_index(self) -> int:
        return self.progress.index

    @property
    def error_m(self) -> float:
        """Distance (m) of the object to the reference ahead of the progress index."""
        return self.progress.error_m

    def _out(self, path, speed, step: str = "") -> TickOutput:
        M = len(self.ref)
        return TickOutput(path, speed, self.state, self.state == "done", self.failure, self.pushes_done,
                          self.progress_index / max(M - 1, 1), self.error_m,
                          None if self.exec.u is None else self.exec.u.copy(), step)

    def _fail(self, reason: str, pusher) -> TickOutput:
        self.state, self.failure = "failed", reason
        return self._out(_hold(pusher), 0.0)

    def interrupt(self) -> None:
        """Abandon the current control (the caller moved the pusher away, e.g. while no pose came):
        the next control is planned afresh and executed normally, with a reposition."""
        if self.exec.busy:
            self.exec.abandon()
            self.interruptions += 1
        self.last_u = None

    def tick(self, inp: TickInput) -> TickOutput:
        if self.state != "tracking":
            return self._out(_hold(inp.pusher_xy), 0.0)
        pose = np.asarray(inp.object_pose, dtype=float)
        self.ticks += 1
        if self.path and np.hypot(*(pose[:2] - self.path[-1][:2])) > self.cfg.jump_m and self.exec.busy:
            self.interrupt()  # knocked: the control in progress was planned for the old pose
            self.disturbances += 1
        self.path.append(pose.copy())
        self.progress.update(pose)
        if self._reached_goal(pose):
            self.state = "done"
            return self._out(_hold(inp.pusher_xy), 0.0)
        reason = self._abort_reason(pose)
        if reason:
            return self._fail(reason, inp.pusher_xy)
        step = self.exec.tick(pose, inp.pusher_xy) if self.exec.busy else None
        if step is not None and step.finished is not None:
            self._on_outcome(step.finished)
        plan, planned_before = None, self.mpc_result
        if not self.exec.busy:
            step = self._start_control(pose, inp.pusher_xy)
            if self.mpc_result is not planned_before:
                plan = self._plan_note()
        out = self._out(step.path, step.speed_mps, step.phase)
        out.plan = plan
        return out

    def _plan_note(self) -> PlanNote:
        r = self.mpc_result
        costs = np.asarray(r.costs, dtype=float)
        end = np.asarray(r.best_rollout, dtype=float)[-1]
        return PlanNote(control=(float(r.control[0]), float(r.control[1])), cost=float(r.cost),
                        greedy_cost=float(costs[0]) if len(costs) else None,
                        keep_cost=float(costs[1]) if len(costs) > 1 and not self._planned_relaxed else None,
                        median_cost=float(np.median(costs)) if len(costs) else None,
                        relaxed=self._planned_relaxed, progress_index=self.progress_index,
                        target_index=int(r.target_index), predicted_end=(float(end[0]), float(end[1]), float(end[2])))

    def _reached_goal(self, pose: np.ndarray) -> bool:
        c, M, j = self.cfg, len(self.ref), self.progress_index
        return j >= M - 1 or (j >= M - 1 - c.goal_window
                              and np.hypot(*(pose[:2] - self.ref[-1, :2])) < c.goal_tolerance_m)

    def _abort_reason(self, pose: np.ndarray) -> str | None:
        """Why tracking must stop now (each reason names its rule), else None."""
        c = self.cfg
        ws = self.exec.cfg.workspace
        if ws is not None and not ws.contains(pose[0], pose[1]):
            return (f"object left the workspace: its centre ({pose[0]:.3f}, {pose[1]:.3f}) m is outside the "
                    "region the pusher can reach")
        stalled_s = self.progress.ticks_without_progress * self.exec.cfg.tick_s
        if stalled_s > c.no_progress_s:
            M = len(self.ref)
            return (f"no progress for {c.no_progress_s:.0f} s of loop time: progress index "
                    f"{self.progress_index}/{M - 1}, error {self.error_m * 1e3:.1f} mm, object at "
                    f"({pose[0]:.3f}, {pose[1]:.3f}) m")
        if self.ticks > c.max_ticks:
            return f"max ticks ({c.max_ticks}) reached"
        return None

    def _start_control(self, pose: np.ndarray, pusher: np.ndarray) -> ExecStep:
        c = self.cfg
        u_prev = self.last_u
        if self._relax > 0:
            self._relax -= 1
            u_prev = None
        self._planned_relaxed = u_prev is None
        planner = self._planner
        if c.far_lookahead > 0 and self.error_m > c.far_error_m:
            planner = self._far_planner
        self.mpc_result = planner.plan(pose, self.progress_index, self.models, self.rng, u_prev,
                                       reachable=lambda U: self.exec.reachable(U, pose),
                                       footprint=self.exec.reach_footprint() if planner.cfg.reach_cost_weight else None)
        self.exec.start(self.mpc_result.control, pose, pusher, u_prev)
        return self.exec.tick(pose, pusher)

    def _is_empty(self, o: PushOutcome) -> bool:
        c = self.cfg
        return not o.touched or (float(np.hypot(*o.motion[:2])) < c.empty_translation_m
                                 and abs(float(o.motion[2])) < c.empty_rotation_rad)

    def _on_outcome(self, o: PushOutcome) -> None:
        self.outcomes.append(o)
        if self._is_empty(o):
            self._on_empty_push()
            return
        self.empty_pushes = 0
        self.pushes_done += 1
        self.last_u = o.u.copy()
        self._check_runaway()
        if float(np.hypot(*o.motion[:2])) > self.cfg.max_sample_motion_m:
            self.disturbances += 1  # knocked or dragged while pushed: the motion is not this control's
            return
        if self.online_update:
            c = self.cfg
            forget = c.forget_radius if c.forget_after > 0 and self.pushes_done >= c.forget_after else None
            self.dataset.add(o.u, o.motion, forget)
            self.models.refit(self.dataset)

    def _on_empty_push(self) -> None:
        """A missed or empty push: execute the next control normally; after ``max_empty_pushes`` in a
        row re-approach from the virtual circle (the pusher may be working beside the object)."""
        self.empty_pushes += 1
        self.last_u = None
        if self.empty_pushes >= max(int(self.cfg.max_empty_pushes), 1):
            self.exec.forget_contacts()
            self.empty_pushes = 0
            self.reapproaches += 1

    def _check_runaway(self) -> None:
        """Arm the recovery (see ``TrackerConfig``) from the error at the end of this push."""
        c = self.cfg
        if c.recovery_controls <= 0:
            return
        e = self._push_errors
        e.append(self.error_m)
        k = max(int(c.recovery_growth), 1)
        growing = len(e) > k and all(e[-i] > e[-i - 1] for i in range(1, k + 1))
        if e[-1] > c.recovery_hard_m or (e[-1] > c.recovery_error_m and growing):
            self._relax = c.recovery_controls
            self.recoveries += 1
            e.clear()
