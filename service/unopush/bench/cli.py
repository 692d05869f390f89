"""`unopush bench <name> [--json]`: dispatch to ``unopush.bench.<name>.main(argv)``."""

from __future__ import annotations

import importlib
import sys

BENCHES = {
    "mpc": "unopush.bench.mpc",
    "tick": "unopush.bench.tick",
    "precision": "unopush.bench.precision",
    "sim": "unopush_sim.bench",
    "reach": "unopush_sim.reach",
    "perception": "unopush.bench.perception",
}


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in BENCHES:
        print(f"usage: unopush bench {{{','.join(BENCHES)}}} [--json]", file=sys.stderr)
        return 2
    return int(importlib.import_module(BENCHES[argv[0]]).main(argv[1:]) or 0)
