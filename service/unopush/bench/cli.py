"""`unopush bench <name> [options]`: micro-benchmarks printing one JSON object as their last stdout line.

The options of ``mpc``, ``tick`` and ``perception`` are checked here (``--help`` prints them, an
unknown option exits 2 before anything runs) and handed on in the form their ``main`` reads; the
other benches parse their own options.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from unopush.client.options import Parser, add_alias

BENCHES = {
    "mpc": "unopush.bench.mpc",
    "tick": "unopush.bench.tick",
    "precision": "unopush.bench.precision",
    "sim": "unopush_sim.bench",
    "reach": "unopush_sim.reach",
    "perception": "unopush.bench.perception",
    "soak": "unopush.bench.soak",
}
SUMMARY = {
    "mpc": "time mpc_control against the naive scikit-learn loop",
    "tick": "time whole Tracker ticks in the synthetic push world",
    "precision": "float32 rollouts against float64: fits, decisions, closed loops",
    "sim": "physics, rendering and lockstep tick of the PyBullet endpoint",
    "reach": "the Panda's reachable pusher workspace on the table",
    "perception": "frame-to-pose latency of the C++ perception sidecar",
    "soak": "back-to-back wall-clock goals with perception: memory growth, overruns, jitter",
}


def _mpc(argv: list[str]) -> list[str]:
    p = _parser("mpc")
    p.add_argument("--quick", action="store_true", help="20 timed calls per configuration instead of 200")
    a = p.parse_args(argv)
    return _flags(quick=a.quick, json=a.json)


def _tick(argv: list[str]) -> list[str]:
    p = _parser("tick")
    p.add_argument("--quick", action="store_true", help="at least 10 refits and 100 ticks instead of 50 and 600")
    p.add_argument("--refits", type=int, help="at least this many online refits (default 50; 10 with --quick)")
    a = p.parse_args(argv)
    return _flags(quick=a.quick, json=a.json) + ([] if a.refits is None else ["--refits", str(a.refits)])


def _perception(argv: list[str]) -> list[str]:
    p = _parser("perception", epilog="Arguments after `--` are passed on to the sidecar.")
    p.add_argument("--frames", type=int, default=300, help="frames to publish (default 300)")
    p.add_argument("--rate-hz", type=float, default=25.0, help="publish rate (default 25 Hz)")
    add_alias(p, "--rate", dest="rate_hz", type=float)
    cut = argv.index("--") if "--" in argv else len(argv)
    a = p.parse_args(argv[:cut])
    return ["--frames", str(a.frames), "--rate", repr(a.rate_hz), *_flags(json=a.json), *argv[cut:]]


CHECKED = {"mpc": _mpc, "tick": _tick, "perception": _perception}


def _parser(name: str, epilog: str | None = None) -> Parser:
    module_doc = importlib.import_module(BENCHES[name]).__doc__
    p = Parser(prog=f"unopush bench {name}", description=module_doc, epilog=epilog,
               formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", action="store_true", help="only the JSON object (no rows on stderr)")
    return p


def _flags(**flags: bool) -> list[str]:
    return [f"--{name}" for name, on in flags.items() if on]


def _usage() -> str:
    lines = [f"usage: unopush bench {{{','.join(BENCHES)}}} [--json] [options]", "", "benches:"]
    lines += [f"  {name:<11} {SUMMARY[name]}" for name in BENCHES]
    lines += ["", "unopush bench <name> --help shows the options of one bench."]
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if argv and argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    if not argv or argv[0] not in BENCHES:
        print(_usage(), file=sys.stderr)
        return 2
    name, rest = argv[0], argv[1:]
    if name in CHECKED:
        rest = CHECKED[name](rest)
    return int(importlib.import_module(BENCHES[name]).main(rest) or 0)
