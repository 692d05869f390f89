"""`unopush bench tick [--json] [--quick]`: time whole Tracker ticks (MPC Q=50, L=20, N=50 + online
update and fixed-hyper-parameter refit) in the SYNTHETIC push world.

Episodes (a 0.15 m circle on object X) are driven until at least ``--refits`` (default 50; 10 with
``--quick``) online refits happened and at least 600 ticks were timed (a new episode starts with
fresh models when one ends). Reported: all ticks (p50/p99/max), the ticks that ran the MPC, the
ticks that ran an online update + refit (these also run the MPC), and the refit calls alone.
Last stdout line: one JSON object ``{"bench": "tick", ...}``.
"""

from __future__ import annotations

import json
import time

import numpy as np

from unopush.core.mpc import MPCConfig
from unopush.core.session import TickInput, Tracker
from unopush.core.synthetic import CYLINDER_X, SyntheticPushWorld
from unopush.core.synthetic_runs import synthetic_models
from unopush.core.trajectories import anchor_at, circle


def _pct(v: list[float], q: float) -> float | None:
    return round(float(np.percentile(v, q)), 3) if v else None


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    min_refits = 10 if quick else 50
    if "--refits" in argv:
        min_refits = int(argv[argv.index("--refits") + 1])
    min_ticks = 100 if quick else 600
    max_ticks = 20000
    base = synthetic_models(50)
    tick_ms, mpc_ms, update_ms, refit_ms = [], [], [], []
    episodes = 0
    while (len(refit_ms) < min_refits or len(tick_ms) < min_ticks) and len(tick_ms) < max_ticks:
        world = SyntheticPushWorld(CYLINDER_X, pusher_xy=(-0.06, 0.0), rng=np.random.default_rng(1 + episodes))
        ref = anchor_at(circle(0.15), world.pose)
        tr = Tracker(base.copy(), ref, MPCConfig(samples=50, horizon=20), online_update=True,
                     rng=np.random.default_rng(episodes))
        orig_refit = tr.models.refit
        n_refit = [0]

        def timed_refit(ds, orig_refit=orig_refit, n_refit=n_refit):
            t = time.perf_counter()
            out = orig_refit(ds)
            refit_ms.append((time.perf_counter() - t) * 1e3)
            n_refit[0] += 1
            return out

        tr.models.refit = timed_refit
        pose, pusher = world.pose, world.pusher
        episodes += 1
        while len(tick_ms) < max_ticks:
            before_refits, before_mpc = n_refit[0], tr.mpc_result
            t = time.perf_counter()
            out = tr.tick(TickInput(pose, pusher))
            dt = (time.perf_counter() - t) * 1e3
            if out.phase in ("done", "failed"):
                break
            tick_ms.append(dt)
            if n_refit[0] > before_refits:
                update_ms.append(dt)
            if tr.mpc_result is not before_mpc:
                mpc_ms.append(dt)
            pose, pusher = world.step(out.path, out.speed_mps, 0.05)
            if len(refit_ms) >= min_refits and len(tick_ms) >= min_ticks:
                break
    res = {"bench": "tick", "ticks": len(tick_ms), "episodes": episodes,
           "p50_ms": _pct(tick_ms, 50), "p99_ms": _pct(tick_ms, 99),
           "max_ms": round(float(np.max(tick_ms)), 3) if tick_ms else None,
           "mpc_ticks": len(mpc_ms), "mpc_tick_p50_ms": _pct(mpc_ms, 50), "mpc_tick_p99_ms": _pct(mpc_ms, 99),
           "update_ticks": len(update_ms), "update_tick_p50_ms": _pct(update_ms, 50),
           "update_tick_p99_ms": _pct(update_ms, 99),
           "refits": len(refit_ms), "refit_p50_ms": _pct(refit_ms, 50), "refit_p99_ms": _pct(refit_ms, 99)}
    print(json.dumps(res))
    return 0
