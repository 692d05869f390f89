"""`unopush bench soak [--minutes 10] [--radius-m 0.05] [--json]`: back-to-back goals on the wall clock
with perception in the loop, for memory growth and tick timing.

Starts its own stack (router, PyBullet sim in realtime, the C++ sidecar ``uno-perception`` on the
rendered frames, service in wall-clock mode) and runs goals one after the other until ``--minutes``
of wall time have passed (the goal running then is finished): small circles about object X (radius
``--radius-m``, turning left and right in turn, ``anchor: auto``) with the analytic model of X's
spec (``models: {"source": "analytic", ...}``: nothing to learn). When the object has drifted more
than 5 cm from the table centre it is reset there before the next goal.

Measured: goals run and failed (an aborted or rejected goal, with its reason); the tick timing:
``jitter_p50_ms``, ``jitter_p99_ms``, ``jitter_max_ms`` over every tick of every goal, from each tick's
``GoalFeedback.tick_late_ms`` (how late the service's loop woke after the tick's slot; a tick whose
feedback was lost is missing from them, ``ticks_timed`` says how many are in); ``overruns``: the sum
over goals of each goal's ``tick_overruns`` (its result; the largest value the status polls saw
otherwise); ``jitter_p99_window_max_ms``: the largest ``tick_lateness_ms_p99`` of ``status/service``
polled every second (each a p99 over the service's last 200 ticks); ``feedback_gap_max_ms``: the
largest gap between two consecutive ticks' feedback at this client minus the loop period (so it also
holds compute-time variation and transport); the resident memory of each child with its descendants
(``/proc/<pid>/status`` VmRSS) 1 s after the end of the first goal and at the end, and its growth in %;
``service_rss_mb_after_goal``: the service's after every goal, to tell a plateau from a leak;
``anon_mb``, ``anon_growth_pct``, ``service_anon_mb_after_goal``: the same for ``RssAnon``, the
anonymous part (heap, stacks) that a leak grows, without the library pages the kernel drops and
faults back in (``unopush.bench.rss``); ``shmem_mb_end``: each child's ``RssShmem`` at the end, the
Zenoh shared-memory pools it maps (16 MiB each).

The last stdout line is one JSON object ``{"bench": "soak", "minutes": ..., "goals": ..., "failed": ...,
"overruns": ..., "jitter_p99_ms": ..., "jitter_max_ms": ..., "rss_mb": {...}, "rss_growth_pct": {...},
...}``. Ctrl-C or SIGTERM cancels the running goal, stops the stack and still prints the JSON of the goals
that ended (``"interrupted": true`` and the canceled ``interrupted_goal``, counted neither as run nor
as failed).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time
import uuid
from dataclasses import dataclass, field

import numpy as np

from unopush.bench.rss import tree_rss_mb
from unopush.client.common import Client
from unopush.errors import UnoPushError
from unopush.protocol import GoalFeedback, GoalResult
from unopush.stack.supervisor import Stack, StackConfig

OBJECT = "X"
CENTRE = (0.0, 0.0, 0.0)       # where X starts and where a drifted X is put back
RESET_DRIFT_M = 0.05           # m from CENTRE beyond which the object is reset before the next goal
GOAL_MAX_S = 300.0             # s, the goal's max_duration_s (wall clock; slow on a loaded machine)
STATUS_PERIOD_S = 1.0          # s between two status/service polls during a goal
LOOP_PERIOD_S = 0.05           # s, the service's default 20 Hz loop
# s after a goal's result before the memory is read: the service hands its free heap pages back in a
# worker thread just after publishing the result, and a read at once caught it before or after that
SETTLE_S = 1.0


@dataclass
class Timing:
    """Tick timing collected while goals run: every tick's lateness from its feedback, the status polls
    (overruns) and feedback arrival times."""

    overruns_by_goal: dict[str, int] = field(default_factory=dict)
    lateness_p99_ms: list[float] = field(default_factory=list)   # windowed p99s of the status polls
    late_ms: list[float] = field(default_factory=list)           # every tick's GoalFeedback.tick_late_ms
    max_gap_s: float = 0.0
    _last: tuple[str, int, float] | None = None  # goal, tick, arrival of the last feedback

    def on_status(self, status: dict) -> None:
        goal = status.get("detail", {}).get("active_goal")
        if goal is None:
            return
        overruns = int(status.get("counters", {}).get("tick_overruns", 0))
        self.overruns_by_goal[goal] = max(self.overruns_by_goal.get(goal, 0), overruns)
        p99 = status.get("timing", {}).get("tick_lateness_ms_p99")
        if p99 is not None and math.isfinite(p99) and p99 > 0.0:
            self.lateness_p99_ms.append(float(p99))

    def on_result(self, result: GoalResult) -> None:
        """A goal's own overrun count (exact, where the status polls can miss its last second)."""
        overruns = result.timing.get("tick_overruns")
        if overruns is not None:
            self.overruns_by_goal[result.goal_id] = max(self.overruns_by_goal.get(result.goal_id, 0), int(overruns))

    def on_feedback(self, feedback: GoalFeedback) -> None:
        now = time.monotonic()
        if feedback.tick_late_ms is not None:
            self.late_ms.append(float(feedback.tick_late_ms))
        last = self._last
        if last is not None and last[0] == feedback.goal_id and feedback.tick == last[1] + 1:
            self.max_gap_s = max(self.max_gap_s, now - last[2])
        self._last = (feedback.goal_id, feedback.tick, now)

    def summary(self) -> dict:
        late = np.asarray(self.late_ms)
        pct = (lambda q: round(float(np.percentile(late, q)), 3)) if late.size else (lambda q: None)  # noqa: E731
        return {"overruns": sum(self.overruns_by_goal.values()),
                "jitter_p50_ms": pct(50), "jitter_p99_ms": pct(99),
                "jitter_max_ms": round(float(late.max()), 3) if late.size else None, "ticks_timed": int(late.size),
                "jitter_p99_window_max_ms": round(max(self.lateness_p99_ms, default=0.0), 2),
                "feedback_gap_max_ms": round(max(self.max_gap_s - LOOP_PERIOD_S, 0.0) * 1e3, 2),
                "status_samples": len(self.lateness_p99_ms)}


class StatusPoller:
    """Polls ``status/service`` in a thread while a goal runs."""

    def __init__(self, client: Client, timing: Timing):
        self.client = client
        self.timing = timing
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self.stop.wait(STATUS_PERIOD_S):
            try:
                replies = self.client.get(self.client.keys.status("service"), timeout_s=STATUS_PERIOD_S)
            except Exception:  # noqa: BLE001 - a missed poll is a missed sample, not a failed soak
                continue
            for raw in replies:
                self.timing.on_status(json.loads(raw))

    def __enter__(self) -> StatusPoller:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.thread.join(5.0)


def _service_pose(client: Client) -> dict | None:
    for raw in client.get(client.keys.status("service"), timeout_s=2.0):
        pose = json.loads(raw).get("detail", {}).get("pose")
        if pose and pose.get("object") == OBJECT:
            return pose
    return None


def _wait_pose_near(client: Client, target, tolerance_m: float, timeout_s: float = 60.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        pose = _service_pose(client)
        if pose and math.hypot(pose["x"] - target[0], pose["y"] - target[1]) <= tolerance_m:
            return pose
        time.sleep(0.3)
    raise UnoPushError(f"the service never saw {OBJECT} within {tolerance_m * 1e3:.0f} mm of {target}")


def _reset_if_drifted(client: Client) -> bool:
    """Put the object back at the centre when it has drifted off; True when it was reset."""
    pose = _service_pose(client)
    if pose is not None and math.hypot(pose["x"] - CENTRE[0], pose["y"] - CENTRE[1]) <= RESET_DRIFT_M:
        return False
    req = json.dumps({"schema": 1, "object": OBJECT, "pose": list(CENTRE)}).encode()
    replies = client.get(client.keys.sim_reset, req, timeout_s=10.0)
    if not replies or not json.loads(replies[0]).get("ok"):
        raise UnoPushError(f"reset of {OBJECT} failed: {replies}")
    _wait_pose_near(client, CENTRE, 0.005)
    return True


def _goal(index: int, radius_m: float, spec: dict) -> dict:
    return {"schema": 1, "goal_id": f"soak-{index}-{uuid.uuid4().hex[:6]}", "client_id": "soak",
            "reference": {"kind": "circle", "radius_m": radius_m, "clockwise": index % 2 == 1},
            "anchor": "auto", "models": {"source": "analytic", "spec": spec}, "online_update": False,
            "max_duration_s": GOAL_MAX_S}


@dataclass
class SoakRun:
    """What ran so far: printed as the JSON even when the soak is interrupted."""

    goals: int = 0
    failures: list[dict] = field(default_factory=list)
    mae_mm: list[float] = field(default_factory=list)
    resets: int = 0
    rss_first_goal: dict[str, float] = field(default_factory=dict)
    anon_first_goal: dict[str, float] = field(default_factory=dict)
    service_rss_after_goal: list[float] = field(default_factory=list)   # the service's VmRSS, MB, after each goal
    service_anon_after_goal: list[float] = field(default_factory=list)  # and its RssAnon
    rss_end: dict[str, float] = field(default_factory=dict)
    anon_end: dict[str, float] = field(default_factory=dict)
    shmem_end: dict[str, float] = field(default_factory=dict)  # RssShmem: Zenoh's shared-memory pools mapped
    interrupted: bool = False
    interrupted_goal: str | None = None  # canceled by Ctrl-C/SIGTERM: counted neither as run nor as failed
    error: str | None = None


def _rss(stack: Stack, field: str = "VmRSS") -> dict[str, float]:
    return {c.name: round(tree_rss_mb(c.proc.pid, field), 1) for c in stack.children}


def _growth(first: dict[str, float], end: dict[str, float]) -> tuple[dict, dict]:
    mb = {name: {"first_goal": first.get(name), "end": value} for name, value in end.items()}
    pct = {name: round((v["end"] - v["first_goal"]) / v["first_goal"] * 100.0, 1) if v["first_goal"] else None
           for name, v in mb.items()}
    return mb, pct


def _one_goal(client: Client, index: int, args, spec: dict, timing: Timing, run: SoakRun) -> None:
    from unopush.errors import GoalRejected, GoalTimeout

    goal = _goal(index, args.radius, spec)
    with StatusPoller(client, timing):
        try:
            handle = client.submit(goal, on_feedback=timing.on_feedback)
        except GoalRejected as exc:
            run.goals += 1
            run.failures.append({"goal": goal["goal_id"], "reason": f"rejected ({exc.code}): {exc.reason}"})
            return
        try:
            result: GoalResult = handle.wait(GOAL_MAX_S + 60.0)
        except GoalTimeout as exc:  # the service never settled it: a failure, and the next goal may still run
            handle.cancel_quietly(wait_s=5.0)
            run.goals += 1
            run.failures.append({"goal": goal["goal_id"], "reason": str(exc)})
            return
        except KeyboardInterrupt:
            run.interrupted_goal = goal["goal_id"]
            handle.cancel_quietly(wait_s=5.0)
            raise
    run.goals += 1
    timing.on_result(result)
    if result.status != "succeeded":
        run.failures.append({"goal": goal["goal_id"], "reason": f"{result.status}: {result.reason}"})
    elif result.mae_mm is not None:
        run.mae_mm.append(result.mae_mm)
    if not args.json:
        print(json.dumps({"goal": goal["goal_id"], "status": result.status, "mae_mm": result.mae_mm,
                          "duration_s": round(result.duration_s, 1)}), file=sys.stderr, flush=True)


def _soak(stack: Stack, args, timing: Timing, run: SoakRun) -> None:
    from unopush_sim.spec import builtin_spec_data

    spec = builtin_spec_data(OBJECT)
    cli = argparse.Namespace(connect=stack.endpoint, prefix=stack.config.prefix)
    with Client(cli) as client:
        _wait_pose_near(client, CENTRE, RESET_DRIFT_M)
        deadline = time.monotonic() + args.minutes * 60.0
        while time.monotonic() < deadline:
            dead = [c.name for c in stack.children if c.proc.poll() is not None]
            if dead:
                raise UnoPushError(f"{', '.join(dead)} exited during the soak")
            run.resets += _reset_if_drifted(client)
            _one_goal(client, run.goals, args, spec, timing, run)
            time.sleep(SETTLE_S)
            rss, anon = _rss(stack), _rss(stack, "RssAnon")
            run.service_rss_after_goal.append(rss.get("service", 0.0))
            run.service_anon_after_goal.append(anon.get("service", 0.0))
            if run.goals == 1 and not run.rss_first_goal:
                run.rss_first_goal, run.anon_first_goal = rss, anon


def run(args) -> dict:
    sim_args = [] if args.camera_hz is None else ["--camera-hz", repr(args.camera_hz)]
    config = StackConfig(lockstep=False, object=OBJECT, perception=True, camera=True, store_dir=args.store,
                         runs_dir=args.runs, service_config=args.service_config, extra_sim_args=sim_args)
    timing, soak = Timing(), SoakRun()
    started = time.monotonic()
    stack = Stack(config, echo=args.verbose)
    try:
        stack.start()
        _soak(stack, args, timing, soak)
    except KeyboardInterrupt:
        soak.interrupted = True
    except UnoPushError as exc:
        soak.error = str(exc)
    finally:
        if stack.children:
            soak.rss_end, soak.anon_end = _rss(stack), _rss(stack, "RssAnon")
            soak.shmem_end = _rss(stack, "RssShmem")
        stack.stop()
    return _report(args, soak, timing, time.monotonic() - started)


def _report(args, soak: SoakRun, timing: Timing, wall_s: float) -> dict:
    rss, growth = _growth(soak.rss_first_goal, soak.rss_end)
    anon, anon_growth = _growth(soak.anon_first_goal, soak.anon_end)
    out = {"bench": "soak", "minutes": args.minutes, "goals": soak.goals, "failed": len(soak.failures),
           **timing.summary(), "rss_mb": rss, "rss_growth_pct": growth,
           "anon_mb": anon, "anon_growth_pct": anon_growth, "shmem_mb_end": soak.shmem_end,
           "service_rss_mb_after_goal": soak.service_rss_after_goal,
           "service_anon_mb_after_goal": soak.service_anon_after_goal, "failures": soak.failures,
           "resets": soak.resets, "radius_m": args.radius, "wall_s": round(wall_s, 1),
           "mean_mae_mm": round(sum(soak.mae_mm) / len(soak.mae_mm), 2) if soak.mae_mm else None,
           "pose_source": "perception", "clock": "wall", "service_config": args.service_config,
           "camera_hz": args.camera_hz}
    if soak.interrupted:
        out.update(interrupted=True, interrupted_goal=soak.interrupted_goal)
    if soak.error is not None:
        out["error"] = soak.error
    return out


def _parser() -> argparse.ArgumentParser:
    from unopush.client.options import Parser

    p = Parser(prog="unopush bench soak", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--minutes", type=float, default=10.0, help="wall time to start goals in (default 10)")
    p.add_argument("--radius-m", dest="radius", type=float, default=0.03, help="circle radius (default 0.03 m)")
    p.add_argument("--service-config", help="ServiceConfig JSON for the service (docs/service.md), e.g. "
                   '{"loop": {"pose_stale_s": 1.0}} on a loaded machine')
    p.add_argument("--camera-hz", type=float, help="the sim's frame rate (default: the sim's, 20 Hz)")
    p.add_argument("--store", default="runs/soak-models", help="the service's model store (nothing is saved)")
    p.add_argument("--runs", default="runs/soak", help="the service's run records")
    p.add_argument("--json", action="store_true", help="only the JSON object (no per-goal rows on stderr)")
    p.add_argument("-v", "--verbose", action="store_true", help="echo the children's logs on stderr")
    return p


def main(argv: list[str]) -> int:
    from pathlib import Path

    from unopush.stack.sidecar import find_perception_binary, missing_binary_message

    args = _parser().parse_args(argv)
    if args.minutes <= 0:
        _parser().error("--minutes must be positive")
    if find_perception_binary() is None:
        print(f"unopush bench soak: {missing_binary_message()}", file=sys.stderr)
        return 1
    args.store, args.runs = Path(args.store), Path(args.runs)
    out = run(args)
    print(json.dumps(out), flush=True)
    return 1 if out.get("error") else 0
