"""Seeded runs on the SYNTHETIC push world (tests and benchmarks only): fitted bench models,
exploration (Alg. 2), tracking (Alg. 1) and the grid of the closed-loop study.

Pure: every random draw comes from Generators seeded by the arguments, so a run repeats bit for bit;
wall-clock time enters only through an injected ``clock`` (``unopush study synthetic`` passes
``time.perf_counter``). ``unopush.bench.study`` is the command; tests/core use these directly.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from unopush.core.execution import ExecutionConfig
from unopush.core.gp import PushModels
from unopush.core.mpc import MPCConfig
from unopush.core.session import Explorer, TickInput, Tracker, TrackerConfig
from unopush.core.synthetic import BOX_B, CYLINDER_X, SyntheticObject, SyntheticPushWorld, analytic_push_dataset
from unopush.core.trajectories import anchor_at, circle, tracking_errors

#: A and D are synthetic stand-ins of the sim's bowl (r = 0.08 m on a foot ring of radius 0.045 m) and
#: sugar box lying flat (0.175 x 0.089 m); quasi-static, so only their geometry and limit surface
OBJECTS: dict[str, SyntheticObject] = {
    "X": CYLINDER_X, "B": BOX_B,
    "A": SyntheticObject("disc", (0.08, 0.08), (0.0, 0.0), 0.045, "A"),
    "D": SyntheticObject("box", (0.0875, 0.0445), (0.0, 0.0), 0.042, "D"),
}
#: setting -> (learn on the target?, online update?)
SETTINGS: dict[int, tuple[bool, bool]] = {1: (False, False), 2: (False, True), 3: (True, False), 4: (True, True)}
TICK_S = 0.05


def synthetic_models(n: int, seed: int = 0) -> PushModels:
    """Models fitted on n samples of ``analytic_push_dataset`` (the benchmarks' and tests' models)."""
    rng = np.random.default_rng(seed)
    return PushModels().fit(analytic_push_dataset(n, rng), rng=rng)


def explore(obj: SyntheticObject, n: int, seed: int, exec_cfg: ExecutionConfig | None = None) -> PushModels:
    """Alg. 2 on the synthetic world: ``n`` random pushes, then fit both GPs."""
    rng = np.random.default_rng(seed)
    world = SyntheticPushWorld(obj, rng=np.random.default_rng(seed + 100))
    ex = Explorer(n, exec_cfg, rng)
    pose, pusher = world.pose, world.pusher
    for _ in range(20000):
        out = ex.tick(TickInput(pose, pusher))
        if out.done or out.phase == "failed":
            break
        pose, pusher = world.step(out.path, out.speed_mps, TICK_S)
    if not out.done:
        raise RuntimeError(f"exploration on {obj.name} failed: {out.failure}")
    return PushModels(metadata={"object": obj.name}).fit(ex.dataset, rng=rng)


def track(models: PushModels, obj: SyntheticObject, online: bool, seed: int, mpc: MPCConfig,
          exec_cfg: ExecutionConfig | None = None, max_ticks: int = 6000, radius: float = 0.15,
          tracker_cfg: TrackerConfig | None = None, clock=None) -> dict:
    """Track the circle with a copy of ``models``; returns the run's record (errors in mm; with a
    ``clock`` (s, e.g. ``time.perf_counter``) also the run's ``wall_s``)."""
    world = SyntheticPushWorld(obj, rng=np.random.default_rng(seed + 200))
    ref = anchor_at(circle(radius), world.pose)
    tr = Tracker(models.copy(), ref, mpc, exec_cfg, online, np.random.default_rng(seed),
                 cfg=replace(tracker_cfg or TrackerConfig(), max_ticks=max_ticks))
    pose, pusher = world.pose, world.pusher
    t0 = clock() if clock is not None else None
    steps: dict[str, int] = {}  # ticks per executor phase
    while True:
        out = tr.tick(TickInput(pose, pusher))
        steps[out.step] = steps.get(out.step, 0) + 1
        if out.phase in ("done", "failed"):
            break
        pose, pusher = world.step(out.path, out.speed_mps, TICK_S)
    mae, mx = tracking_errors(np.array(tr.path)[:, :2], ref)
    touched = [o for o in tr.outcomes if o.touched]
    rec = {"completed": out.phase == "done", "failure": out.failure, "mae_mm": round(mae * 1e3, 3),
           "max_mm": round(mx * 1e3, 3), "ticks": tr.ticks, "pushes": tr.pushes_done,
           "smoothed": sum(o.smoothed for o in touched), "misses": len(tr.outcomes) - len(touched),
           "recoveries": tr.recoveries, "progress": round(out.progress, 3),
           "ticks_by_step": steps}
    if clock is not None:
        rec["wall_s"] = round(clock() - t0, 2)
    return rec


def run_study(objects: list[str], settings: list[int], Qs: list[int], Ls: list[int], seeds: list[int],
              n: int = 10, max_ticks: int = 6000, mpc: MPCConfig | None = None,
              exec_cfg: ExecutionConfig | None = None, log=None, tracker_cfg: TrackerConfig | None = None,
              clock=None) -> dict:
    """Every (seed, object, setting, Q, L) run (models explored once per learning object and seed);
    ``log(record)`` after each. Returns ``{"study": "synthetic", "runs": [...], "summary": {...}}``."""
    base = mpc or MPCConfig()
    runs = []
    learned: dict[tuple[str, int], PushModels] = {}
    for seed in seeds:
        for name in objects:
            obj = OBJECTS[name]
            for st in settings:
                on_target, online = SETTINGS[st]
                learn_obj = obj if on_target else CYLINDER_X
                key = (learn_obj.name, seed)
                if key not in learned:
                    learned[key] = explore(learn_obj, n, seed, exec_cfg)
                for Q in Qs:
                    for L in Ls:
                        rec = track(learned[key], obj, online, seed, replace(base, samples=Q, horizon=L),
                                    exec_cfg, max_ticks, tracker_cfg=tracker_cfg, clock=clock)
                        rec = {"object": name, "setting": st, "Q": Q, "L": L, "seed": seed, **rec}
                        runs.append(rec)
                        if log is not None:
                            log(rec)
    return {"study": "synthetic", "runs": runs, "summary": summarise(runs)}


def summarise(runs: list[dict]) -> dict:
    """Per (object, setting, Q, L): run and completion counts, MAE median and mean, medians of the
    max error, ticks and pushes."""
    summary: dict[str, list[dict]] = {}
    for rec in runs:
        key = f"{rec['object']}#{rec['setting']}/Q{rec['Q']}/L{rec['L']}"
        summary.setdefault(key, []).append(rec)
    out = {}
    for key, recs in summary.items():
        out[key] = {"runs": len(recs), "completed": sum(r["completed"] for r in recs),
                    "mae_mm_median": round(float(np.median([r["mae_mm"] for r in recs])), 3),
                    "mae_mm_mean": round(float(np.mean([r["mae_mm"] for r in recs])), 3),
                    "max_mm_median": round(float(np.median([r["max_mm"] for r in recs])), 3),
                    "ticks_median": int(np.median([r["ticks"] for r in recs])),
                    "pushes_median": int(np.median([r["pushes"] for r in recs]))}
    return out
