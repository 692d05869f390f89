"""`unopush study synthetic [--json] [--objects X,B] [--settings 1,2,3,4] [--Q 50] [--L 20]
[--seeds 0,1,2] [--N 10] [--max-ticks 6000] [--recovery 1]`: closed-loop precision study on the SYNTHETIC push world.

For every object, setting, Q, L and seed: explore N random pushes (Alg. 2) on the learning object,
then track the circle r = 0.15 m (4 mm waypoints) anchored at the target object's start pose with
the default execution and MPC settings (only Q and L changed). The paper's settings:

* #1 models learned on X, transferred to the target, no online update;
* #2 learned on X, transferred, with online update;
* #3 learned on the target, no update;  #4 learned on the target, with update.

(On X itself #1 = #3 and #2 = #4 up to the random streams.) Every run reports whether it completed,
the failure reason, MAE / max error (mm) of the whole path against the reference, ticks and pushes.
``--Q`` and ``--L`` accept comma lists. The last stdout line is one JSON object
``{"study": "synthetic", "runs": [...], "summary": {...}}`` whose summary holds, per (object,
setting, Q, L), the completion rate and the medians of MAE, ticks and pushes. The runs themselves
are ``unopush.core.synthetic_runs`` (pure and seeded; this module parses the command line).
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace

from unopush.core.session import TrackerConfig
from unopush.core.synthetic_runs import OBJECTS, SETTINGS, run_study


def _ints(s: str) -> list[int]:
    return [int(v) for v in s.split(",") if v]


def _arg(argv: list[str], name: str, default: str) -> str:
    return argv[argv.index(name) + 1] if name in argv and argv.index(name) + 1 < len(argv) else default


def _tracker_cfg(argv: list[str]) -> TrackerConfig:
    """The Tracker's deviations as switched on the command line (the defaults where absent)."""
    d = TrackerConfig()
    return replace(d, update_epsilon=float(_arg(argv, "--epsilon", "nan")) if "--epsilon" in argv else d.update_epsilon,
                   forget_after=int(_arg(argv, "--forget-after", str(d.forget_after))),
                   forget_radius=float(_arg(argv, "--forget-radius", str(d.forget_radius))),
                   far_lookahead=int(_arg(argv, "--far-lookahead", str(d.far_lookahead))),
                   far_error_m=float(_arg(argv, "--far-error", str(d.far_error_m))),
                   recovery_controls=int(_arg(argv, "--recovery", str(d.recovery_controls))))


def main(argv: list[str]) -> int:
    if argv and argv[0] == "sim":
        from unopush.bench import study_sim

        return study_sim.main(argv[1:])
    if not argv or argv[0] != "synthetic":
        print("usage: unopush study sim [--help] | "
              "unopush study synthetic [--json] [--objects X,B] [--settings 1,2,3,4] [--Q 50] "
              "[--L 20] [--seeds 0,1,2] [--N 10] [--max-ticks 6000]", file=sys.stderr)
        return 2
    argv = argv[1:]
    objects = [o for o in _arg(argv, "--objects", "X,B").split(",") if o]
    bad = [o for o in objects if o not in OBJECTS]
    if bad:
        print(f"unknown objects {bad} (have {','.join(OBJECTS)})", file=sys.stderr)
        return 2
    settings = _ints(_arg(argv, "--settings", "1,2,3,4"))
    if any(s not in SETTINGS for s in settings):
        print("settings are 1..4", file=sys.stderr)
        return 2
    quiet = "--json" in argv

    def log(rec):
        if not quiet:
            print(rec, file=sys.stderr)

    res = run_study(objects, settings, _ints(_arg(argv, "--Q", "50")), _ints(_arg(argv, "--L", "20")),
                    _ints(_arg(argv, "--seeds", "0,1,2")), int(_arg(argv, "--N", "10")),
                    int(_arg(argv, "--max-ticks", "6000")), log=log, tracker_cfg=_tracker_cfg(argv),
                    clock=time.perf_counter)
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
