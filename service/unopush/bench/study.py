"""`unopush study synthetic [--json] [--objects X,B] [--settings 1,2,3,4] [--samples 50] [--horizon 20]
[--seeds 0,1,2] [--pushes 10] [--max-ticks 6000] [--recovery 1]`: closed-loop precision study on the
SYNTHETIC push world.

For every object, setting, Q, L and seed: explore N random pushes (Alg. 2) on the learning object,
then track the circle r = 0.15 m (4 mm waypoints) anchored at the target object's start pose with
the default execution and MPC settings (only Q and L changed). The paper's settings:

* #1 models learned on X, transferred to the target, no online update;
* #2 learned on X, transferred, with online update;
* #3 learned on the target, no update;  #4 learned on the target, with update.

(On X itself #1 = #3 and #2 = #4 up to the random streams.) Every run reports whether it completed,
the failure reason, MAE / max error (mm) of the whole path against the reference, ticks and pushes.
``--samples`` (Q) and ``--horizon`` (L) accept comma lists (the older ``--Q``, ``--L`` and ``--N``
still work). The last stdout line is one JSON object ``{"study": "synthetic", "runs": [...],
"summary": {...}}`` whose summary holds, per (object, setting, Q, L), the completion rate and the
medians of MAE, ticks and pushes.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace

import numpy as np

from unopush.core.execution import ExecutionConfig
from unopush.core.gp import PushModels
from unopush.core.mpc import MPCConfig
from unopush.core.session import Explorer, TickInput, Tracker, TrackerConfig
from unopush.core.synthetic import BOX_B, CYLINDER_X, SyntheticObject, SyntheticPushWorld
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
          tracker_cfg: TrackerConfig | None = None) -> dict:
    """Track the circle with a copy of ``models``; returns the run's record (errors in mm)."""
    world = SyntheticPushWorld(obj, rng=np.random.default_rng(seed + 200))
    ref = anchor_at(circle(radius), world.pose)
    tr = Tracker(models.copy(), ref, mpc, exec_cfg, online, np.random.default_rng(seed),
                 cfg=replace(tracker_cfg or TrackerConfig(), max_ticks=max_ticks))
    pose, pusher = world.pose, world.pusher
    t0 = time.perf_counter()
    while True:
        out = tr.tick(TickInput(pose, pusher))
        if out.phase in ("done", "failed"):
            break
        pose, pusher = world.step(out.path, out.speed_mps, TICK_S)
    mae, mx = tracking_errors(np.array(tr.path)[:, :2], ref)
    touched = [o for o in tr.outcomes if o.touched]
    return {"completed": out.phase == "done", "failure": out.failure, "mae_mm": round(mae * 1e3, 3),
            "max_mm": round(mx * 1e3, 3), "ticks": tr.ticks, "pushes": tr.pushes_done,
            "smoothed": sum(o.smoothed for o in touched), "misses": len(tr.outcomes) - len(touched),
            "recoveries": tr.recoveries,
            "progress": round(out.progress, 3), "wall_s": round(time.perf_counter() - t0, 2)}


def _ints(s: str) -> list[int]:
    return [int(v) for v in s.split(",") if v]


def run_study(objects: list[str], settings: list[int], Qs: list[int], Ls: list[int], seeds: list[int],
              n: int = 10, max_ticks: int = 6000, mpc: MPCConfig | None = None,
              exec_cfg: ExecutionConfig | None = None, log=None, tracker_cfg: TrackerConfig | None = None) -> dict:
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
                                    exec_cfg, max_ticks, tracker_cfg=tracker_cfg)
                        rec = {"object": name, "setting": st, "Q": Q, "L": L, "seed": seed, **rec}
                        runs.append(rec)
                        if log is not None:
                            log(rec)
    summary = {}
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
    return {"study": "synthetic", "runs": runs, "summary": out}


def _synthetic_parser() -> argparse.ArgumentParser:
    from unopush.client.options import Parser, add_alias

    d = TrackerConfig()
    p = Parser(prog="unopush study synthetic", description=__doc__,
               formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", action="store_true", help="only the JSON object (no runs on stderr)")
    p.add_argument("--objects", default="X,B", help=f"comma list of {','.join(OBJECTS)} (default X,B)")
    p.add_argument("--settings", type=_ints, default="1,2,3,4", help="comma list of 1..4 (default 1,2,3,4)")
    p.add_argument("--samples", type=_ints, default="50", help="MPC rollouts Q, comma list (default 50)")
    add_alias(p, "--Q", dest="samples", type=_ints)
    p.add_argument("--horizon", type=_ints, default="20", help="MPC horizon L, comma list (default 20)")
    add_alias(p, "--L", dest="horizon", type=_ints)
    p.add_argument("--seeds", type=_ints, default="0,1,2", help="comma list (default 0,1,2)")
    p.add_argument("--pushes", type=int, default=10, help="random pushes N to learn from (default 10)")
    add_alias(p, "--N", dest="pushes", type=int)
    p.add_argument("--max-ticks", type=int, default=6000)
    p.add_argument("--epsilon", type=float, default=d.update_epsilon, help="online update threshold")
    p.add_argument("--forget-after", type=int, default=d.forget_after)
    p.add_argument("--forget-radius-rad", type=float, default=d.forget_radius)
    add_alias(p, "--forget-radius", dest="forget_radius_rad", type=float)
    p.add_argument("--far-lookahead", type=int, default=d.far_lookahead)
    p.add_argument("--far-error-m", type=float, default=d.far_error_m)
    add_alias(p, "--far-error", dest="far_error_m", type=float)
    p.add_argument("--recovery", type=int, default=d.recovery_controls, help="recovery controls")
    return p


def _usage() -> str:
    return ("usage: unopush study {sim,synthetic} [options]\n\n"
            "  sim        the transfer study on the PyBullet simulation, through the service\n"
            "  synthetic  the closed-loop study on the synthetic push world (no processes)\n\n"
            "unopush study <name> --help shows its options.")


def main(argv: list[str]) -> int:
    if argv and argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    if argv and argv[0] == "sim":
        from unopush.bench import study_sim

        return study_sim.main(argv[1:])
    if not argv or argv[0] != "synthetic":
        print(_usage(), file=sys.stderr)
        return 2
    p = _synthetic_parser()
    a = p.parse_args(argv[1:])
    objects = [o for o in a.objects.split(",") if o]
    bad = [o for o in objects if o not in OBJECTS]
    if bad:
        p.error(f"unknown objects {bad} (have {','.join(OBJECTS)})")
    if any(s not in SETTINGS for s in a.settings):
        p.error("settings are 1..4")

    def log(rec):
        if not a.json:
            print(rec, file=sys.stderr)

    tracker_cfg = replace(TrackerConfig(), update_epsilon=a.epsilon, forget_after=a.forget_after,
                          forget_radius=a.forget_radius_rad, far_lookahead=a.far_lookahead, far_error_m=a.far_error_m,
                          recovery_controls=a.recovery)
    res = run_study(objects, a.settings, a.samples, a.horizon, a.seeds, a.pushes, a.max_ticks, log=log,
                    tracker_cfg=tracker_cfg)
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
