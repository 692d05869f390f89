"""`unopush bench precision [--json] [--store DIR] [--closed-loop]`: what float32 rollouts cost in
accuracy (the figures of docs/algorithm.md, "Rollout precision").

* ``fits``: the float32 check on 20 synthetic fits (N in {5, 10, 30, 50, 100}, seeds 0-3): which
  precision each got and how much of ``FLOAT32_TOLERANCE`` it used (``error_ratio``).
* ``decisions``: 40 seeded MPC states (Q = 200, L = 20, bench models N = 50) per cost: the median
  deviation of the rollout costs (m) and the regret of float32's choice under float64's costs (m).
* ``stored`` (``--store DIR``): the check on every model of a model store (e.g. one the sim filled).
* ``closed_loop`` (``--closed-loop``, ~30 s): synthetic X -> box B with online update, seeds 0-5, the
  paper-like loop (no recovery, epsilon 0.05) and the defaults, in float32 and float64.

The last stdout line is one JSON object ``{"bench": "precision", ...}``.
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace

import numpy as np

from unopush.core.mpc import MPCConfig
from unopush.core.rollout_precision import precision_pairs, regret_and_deviation
from unopush.core.synthetic_runs import synthetic_models


def _fits() -> list[dict]:
    rows = []
    for n in (5, 10, 30, 50, 100):
        for seed in range(4):
            k = synthetic_models(n, seed).rollout_kernels("float32")
            rows.append({"N": n, "seed": seed, "precision": str(k.dtype), "error_ratio": round(k.error_ratio, 4)})
    return rows


def _decisions() -> dict:
    models = synthetic_models(50)
    out = {}
    for cost in ("paper", "progress"):
        regrets, deviations = regret_and_deviation(precision_pairs(models, cost))
        out[cost] = {"median_cost_deviation_m": float(np.median(deviations)), "max_regret_m": max(regrets),
                     "median_regret_m": float(np.median(regrets))}
    return out


def _stored(store: str) -> list[dict]:
    from unopush.core.gp import PushModels
    from unopush.service.model_store import ModelStore

    s = ModelStore(store)
    rows = []
    for summary in s.list():
        k = PushModels.from_dict(s.load(summary.name)[1]).rollout_kernels("float32")
        rows.append({"name": summary.name, "precision": str(k.dtype), "error_ratio": round(k.error_ratio, 4)})
    return rows


def _closed_loop() -> list[dict]:
    from unopush.core.session import TrackerConfig
    from unopush.core.synthetic import BOX_B, CYLINDER_X
    from unopush.core.synthetic_runs import explore, track

    paper_like = replace(TrackerConfig(), recovery_controls=0, update_epsilon=None, forget_after=0)
    rows = []
    for precision in ("float32", "float64"):
        for seed in range(6):
            models = explore(CYLINDER_X, 10, seed)
            for name, cfg in (("paper_like", paper_like), ("default", None)):
                r = track(models, BOX_B, True, seed, MPCConfig(kernel_precision=precision), tracker_cfg=cfg)
                rows.append({"precision": precision, "seed": seed, "loop": name, "completed": r["completed"],
                             "mae_mm": r["mae_mm"], "failure": r["failure"]})
    return rows


def main(argv: list[str]) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="unopush bench precision", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--store", help="also check every model of this model store directory")
    ap.add_argument("--closed-loop", action="store_true", help="also the synthetic X -> B closed loops (~30 s)")
    a = ap.parse_args(argv)
    out = {"bench": "precision", "fits": _fits(), "decisions": _decisions()}
    if a.store:
        out["stored"] = _stored(a.store)
    if a.closed_loop:
        out["closed_loop"] = _closed_loop()
    if not a.json:
        fell_back = sum(r["precision"] == "float64" for r in out["fits"])
        print(f"{fell_back} of {len(out['fits'])} synthetic fits fell back to float64; decisions "
              f"{out['decisions']}", file=sys.stderr)
    print(json.dumps(out))
    return 0
