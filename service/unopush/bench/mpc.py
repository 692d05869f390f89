"""`unopush bench mpc [--json] [--quick]`: time mpc_control against the naive scikit-learn loop.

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

from unopush.core.gp import PushModels
from unopush.core.mpc import MPCConfig, mpc_control, naive_mpc_control, prepare_reference
from unopush.core.synthetic import analytic_push_dataset
from unopush.core.trajectories import circle


def synthetic_models(n: int, seed: int = 0) -> PushModels:
    """Models fitted on n samples of ``analytic_push_dataset`` (bench input only)."""
    rng = np.random.default_rng(seed)
    return PushModels().fit(analytic_push_dataset(n, rng), rng=rng)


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
    prepared = prepare_reference(ref)
    rows = []
    for N in (10, 50):
        models = synthetic_models(N)
        kern = models.rollout_kernels("float32")
        for L in (5, 20):
            for Q in (0, 10, 50, 200):
                cfg = MPCConfig(samples=Q, horizon=L)  # the default rollout precision (float32, checked)
                cfg64 = replace(cfg, kernel_precision="float64")
                rng, rng64 = np.random.default_rng(0), np.random.default_rng(0)
                fast, fast64 = _times([lambda: mpc_control([0, 0, 0], ref, 0, models, cfg, rng, prepared),  # noqa: B023
                                       lambda: mpc_control([0, 0, 0], ref, 0, models, cfg64, rng64, prepared)],  # noqa: B023
                                      20 if quick else 200)
                naive_reps = 1 if Q * L >= 1000 else 3
                (naive,) = _times([lambda: naive_mpc_control([0, 0, 0], ref, 0, models, cfg, rng)],  # noqa: B023
                                  naive_reps)
                rows.append({"Q": Q, "L": L, "N": N, "M": len(ref), "p50_ms": _pct(fast, 50), "p99_ms": _pct(fast, 99),
                             "naive_p50_ms": _pct(naive, 50, 2), "precision": str(kern.dtype),
                             "float32_error_ratio": round(kern.error_ratio, 4),
                             "float64_p50_ms": _pct(fast64, 50), "float64_p99_ms": _pct(fast64, 99)})
                if "--json" not in argv:
                    print(rows[-1], file=sys.stderr)
    print(json.dumps({"bench": "mpc", "rows": rows}))
    return 0
