"""`unopush bench tick [--json]`: time whole Tracker ticks (MPC Q=50, L=20, N=50 + online update
and fixed-hyper-parameter refit) in the SYNTHETIC push world. Last stdout line: one JSON object."""

from __future__ import annotations

import json
import time

import numpy as np

from unopush.bench.mpc import synthetic_models
from unopush.core.mpc import MPCConfig
from unopush.core.session import TickInput, Tracker
from unopush.core.synthetic import CYLINDER_X, SyntheticPushWorld
from unopush.core.trajectories import anchor_at, circle


def main(argv: list[str]) -> int:
    ticks = 100 if "--quick" in argv else 600
    models = synthetic_models(50)
    world = SyntheticPushWorld(CYLINDER_X, pusher_xy=(-0.06, 0.0), rng=np.random.default_rng(1))
    ref = anchor_at(circle(0.15), world.pose)
    tr = Tracker(models, ref, MPCConfig(samples=50, horizon=20), online_update=True, rng=np.random.default_rng(0))
    refit_ms = []
    orig_refit = tr.models.refit

    def timed_refit(ds):
        t = time.perf_counter()
        out = orig_refit(ds)
        refit_ms.append((time.perf_counter() - t) * 1e3)
        return out

    tr.models.refit = timed_refit
    pose, pusher = world.pose, world.pusher
    tick_ms = []
    for _ in range(ticks):
        t = time.perf_counter()
        out = tr.tick(TickInput(pose, pusher))
        tick_ms.append((time.perf_counter() - t) * 1e3)
        if out.phase in ("done", "failed"):
            break
        pose, pusher = world.step(out.path, out.speed_mps, 0.05)
    res = {"bench": "tick", "ticks": len(tick_ms), "p50_ms": round(float(np.percentile(tick_ms, 50)), 3),
           "p99_ms": round(float(np.percentile(tick_ms, 99)), 3),
           "refit_p50_ms": round(float(np.percentile(refit_ms, 50)), 3) if refit_ms else None,
           "refits": len(refit_ms)}
    print(json.dumps(res))
    return 0
