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
medians of MAE, ticks and pushes. The runs themselves are ``unopush.core.synthetic_runs`` (pure and
seeded; this module parses the command line).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace

from unopush.core.session import TrackerConfig
from unopush.core.synthetic_runs import OBJECTS, SETTINGS, run_study


def _ints(s: str) -> list[int]:
    return [int(v) for v in s.split(",") if v]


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
    from unopush.bench.study_defs import NOT_BUILT, STUDIES

    names = ",".join(["sim", "synthetic", *STUDIES])
    lines = [f"usage: unopush study {{{names}}} [options]", "",
             "  sim         the transfer study on the PyBullet simulation, through the service",
             "  synthetic   the closed-loop study on the synthetic push world (no processes)"]
    lines += [f"  {s.name:<11} {s.summary}" for s in STUDIES.values()]
    lines += ["", "not built: " + ", ".join(NOT_BUILT)] if NOT_BUILT else []
    lines += ["", "unopush study <name> --help shows its options."]
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if argv and argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    if argv and argv[0] == "sim":
        from unopush.bench import study_sim

        return study_sim.main(argv[1:])
    from unopush.bench.study_defs import STUDIES

    if argv and argv[0] in STUDIES:
        from unopush.bench import study_named

        return study_named.main(argv[0], argv[1:])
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
                    tracker_cfg=tracker_cfg, clock=time.perf_counter)
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
