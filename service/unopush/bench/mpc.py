"""`unopush bench mpc [--json] [--quick]`: time the sampling planner against the naive scikit-learn loop.

Grid Q in {0, 10, 50, 200}, L in {5, 20}, N in {10, 50}, M ~ 400 waypoints (0.15 m circle at
2.4 mm). The last stdout line is one JSON object ``{"bench": "mpc", "rows": [...]}``. ``p50_ms`` /
``p99_ms`` time the default configuration (float32 rollouts if the models pass the float32 check;
``precision`` says which ran, ``float32_error_ratio`` the check's margin), ``float64_*`` the float64
rollouts interleaved with them in blocks of 10 calls in the same run, ``naive_p50_ms`` the scikit-learn loop.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace

import numpy as np

from unopush.bench.naive_mpc import naive_mpc_control
from unopush.core.mpc import MPCConfig
from unopush.core.mpc_reference import PreparedReference
from unopush.core.planner import SamplingPlanner
from unopush.core.synthetic_runs import synthetic_models
from unopush.core.trajectories import circle


def _times(fns, reps: int, block: int = 10) -> list[np.ndarray]:
    """Per-call times (ms) of each of ``fns``, interleaved in blocks of ``block`` calls (so they
    share the machine's load while each block runs with warm caches)."""
    out = np.empty((len(fns), reps))
    for start in range(0, reps, block):
        for f, fn in enumerate(fns):
            for i in range(start, min(start + block, reps)):
                t = time.perf_counter()
                fn()
                out[f, i] = time.perf_counter() - t
    return list(out * 1e3)


def _pct(a: np.ndarray, q: float, digits: int = 3) -> float:
    return round(float(np.percentile(a, q)), digits)


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    ref = circle(0.15, spacing=0.0024).points
    prepared = PreparedReference(ref)
    rows = []
    for N in (10, 50):
        models = synthetic_models(N)
        kern = models.rollout_kernels("float32")
        for L in (5, 20):
            for Q in (0, 10, 50, 200):
                cfg = MPCConfig(samples=Q, horizon=L)  # the default rollout precision (float32, checked)
                fast, fast64 = _times([_planner_call(prepared, models, cfg),
                                       _planner_call(prepared, models, replace(cfg, kernel_precision="float64"))],
                                      20 if quick else 200)
                rng = np.random.default_rng(0)
                (naive,) = _times([lambda: naive_mpc_control([0, 0, 0], ref, 0, models, cfg, rng)],  # noqa: B023
                                  1 if Q * L >= 1000 else 3)
                rows.append({"Q": Q, "L": L, "N": N, "M": len(ref), "p50_ms": _pct(fast, 50), "p99_ms": _pct(fast, 99),
                             "naive_p50_ms": _pct(naive, 50, 2), "precision": str(kern.dtype),
                             "float32_error_ratio": round(kern.error_ratio, 4),
                             "float64_p50_ms": _pct(fast64, 50), "float64_p99_ms": _pct(fast64, 99)})
                if "--json" not in argv:
                    print(rows[-1], file=sys.stderr)
    print(json.dumps({"bench": "mpc", "rows": rows}))
    return 0


def _planner_call(prepared: PreparedReference, models, cfg: MPCConfig):
    """One MPC call at the reference's start, as the loop makes it (one planner, its own seeded rng)."""
    planner, rng = SamplingPlanner(prepared, cfg), np.random.default_rng(0)
    return lambda: planner.plan([0, 0, 0], 0, models, rng)
