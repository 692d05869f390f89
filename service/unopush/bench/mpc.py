"""`unopush bench mpc [--json] [--quick]`: time mpc_control against the naive scikit-learn loop.

Grid Q in {0, 10, 50, 200}, L in {5, 20}, N in {10, 50}, M ~ 400 waypoints (0.15 m circle at
2.4 mm). The last stdout line is one JSON object ``{"bench": "mpc", "rows": [...]}``.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from unopush.core.dataset import PushDataset
from unopush.core.gp import PushModels
from unopush.core.mpc import MPCConfig, mpc_control, naive_mpc_control, prepare_reference
from unopush.core.trajectories import circle


def synthetic_models(n: int, seed: int = 0) -> PushModels:
    """Models fitted on n samples of a simple analytic push response (bench input only)."""
    rng = np.random.default_rng(seed)
    ds = PushDataset()
    for _ in range(n):
        u = np.array([rng.uniform(0, 2 * np.pi), rng.uniform(-0.2, 0.2)])
        g = np.array([-0.004 * np.cos(u.sum()), -0.004 * np.sin(u.sum()), 0.03 * u[1]])
        ds.append(u, g + rng.normal(0, 1e-4, 3))
    return PushModels().fit(ds, rng=rng)


def _times(fn, reps: int) -> np.ndarray:
    out = np.empty(reps)
    for i in range(reps):
        t = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t
    return out * 1e3


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    ref = circle(0.15, spacing=0.0024).points
    prepared = prepare_reference(ref)
    rows = []
    for N in (10, 50):
        models = synthetic_models(N)
        for L in (5, 20):
            for Q in (0, 10, 50, 200):
                cfg = MPCConfig(samples=Q, horizon=L)
                rng = np.random.default_rng(0)
                fast = _times(lambda: mpc_control([0, 0, 0], ref, 0, models, cfg, rng, prepared),  # noqa: B023
                              20 if quick else 200)
                naive_reps = 1 if Q * L >= 1000 else 3
                naive = _times(lambda: naive_mpc_control([0, 0, 0], ref, 0, models, cfg, rng),  # noqa: B023
                               naive_reps)
                rows.append({"Q": Q, "L": L, "N": N, "M": len(ref), "p50_ms": round(float(np.percentile(fast, 50)), 3),
                             "p99_ms": round(float(np.percentile(fast, 99)), 3),
                             "naive_p50_ms": round(float(np.percentile(naive, 50)), 2)})
                if "--json" not in argv:
                    print(rows[-1], file=sys.stderr)
    print(json.dumps({"bench": "mpc", "rows": rows}))
    return 0
