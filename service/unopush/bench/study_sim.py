"""`unopush study sim [--json] [--objects A,B,C,D | SPEC.json ...] [--settings 1,2,3,4] [--pushes 10]
[--samples 50] [--horizon 20] [--perception] [--reference circle|square] [--radius-m 0.15] [--side-m 0.2]
[--anchor auto|object] [--seeds 0,1,2]
[--service-config FILE] [--sim-args "--speed-limit-mps 0.25"] [--controller learned|analytic]`: the paper's
transfer study on the PyBullet simulation, end to end.

Starts the whole stack (router, lockstep sim, service; the perception sidecar with ``--perception``,
otherwise the sim's true poses and no rendering, which is much faster), learns a model on X from N
random pushes, learns one on each target when settings #3/#4 are asked for, then for every object and
setting puts the object at the same start pose and tracks the reference (a circle of ``--radius-m``, or a
square of ``--side-m``) through the service (with the goal's ``anchor: auto``: the reference through the
object turned to keep the largest margin to the workspace edge; ``--anchor object`` anchors it at the
object as before):

* #1 learned on X, transferred, no online update;   #2 learned on X, transferred, with update;
* #3 learned on the target, no update;              #4 learned on the target, with update.

``--controller analytic`` runs the same goals with the analytic model of each object's own spec
(``models: {"source": "analytic", "spec": ...}``; docs/algorithm.md, "Analytic model") instead of a
learned one: nothing is learned, the setting only switches the (then idle) online update, and the
rows are marked ``controller: analytic``.

Every run reports status (and the reason of a failure), MAE / max error (mm, tracking phase), steps
and duration. The last stdout line is one JSON object ``{"study": "sim", "runs": [...], "summary":
{...}}``. The summary gives, per setting (``#2``) and per object and setting (``B #2``), the runs, how
many completed, the mean MAE over the completed ones, their worst max error and the mean steps. With
``--seeds 0,1,2`` each seed in turn learns its own model on X and runs every object and setting, in one
stack; each row names its seed. A run gives the same digits as with ``--seed S`` alone.
"""

from __future__ import annotations

import argparse
import json
import shlex
import statistics
import sys
import time
import uuid
from pathlib import Path

from unopush.bench.study_tags import study_tag_map
from unopush.client.common import Client
from unopush.client.goals import submit_and_wait
from unopush.protocol import GoalResult
from unopush.stack.supervisor import Stack, StackConfig

START_POSE = (-0.02, -0.15, 0.0)   # the circle anchored here has its centre at (-0.02, 0)
LEARN_POSE = (-0.02, 0.0, 0.0)
SETTINGS = {1: ("X", False), 2: ("X", True), 3: ("target", False), 4: ("target", True)}


def _object_fields(obj: str) -> tuple[str, dict]:
    """The object's name and the ``sim/reset`` fields that load it: a built-in name, or a spec file
    (``*.json``, e.g. from ``unopush objects random``) sent as a whole spec, mesh paths made absolute."""
    if not obj.endswith(".json"):
        return obj, {"object": obj}
    from unopush_sim.spec import read_spec_file

    data = read_spec_file(obj)
    return str(data.get("name", obj)), {"spec": data}


def _reset(client: Client, obj: str, pose) -> str:
    """Put ``obj`` (built-in name or spec file) at ``pose``; returns its name once the service sees it."""
    name, fields = _object_fields(obj)
    req = json.dumps({"schema": 1, **fields, "pose": list(pose)}).encode()
    replies = client.get(client.keys.sim_reset, req, timeout_s=10.0)
    if not replies or not json.loads(replies[0]).get("ok"):
        raise RuntimeError(f"reset to {obj} failed: {replies}")
    _wait_pose(client, name, pose)
    return name


def _wait_pose(client: Client, obj: str, pose, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for raw in client.get(client.keys.status("service"), timeout_s=2.0):
            seen = json.loads(raw).get("detail", {}).get("pose") or {}
            if seen.get("object") == obj and abs(seen["x"] - pose[0]) < 0.003 and abs(seen["y"] - pose[1]) < 0.003:
                return
        time.sleep(0.3)
    raise RuntimeError(f"the service never saw {obj} at {pose}")


def _spec_data(obj: str) -> dict:
    """The whole spec of ``obj`` (built-in name or spec file, mesh paths absolute) for an analytic goal."""
    from unopush_sim.spec import builtin_spec_data, read_spec_file

    return read_spec_file(obj) if obj.endswith(".json") else builtin_spec_data(obj)


def _goal(reference, models: dict, update: bool, args) -> dict:
    goal = {"schema": 1, "goal_id": f"study-{uuid.uuid4().hex[:8]}", "client_id": "study", "reference": reference,
            "models": models, "online_update": update,
            "mpc": {"horizon": args.L, "samples": args.Q, "seed": args.seed}}
    if reference is not None:
        goal["anchor"] = args.anchor
    return goal


def _learn(client: Client, obj: str, name: str, args) -> None:
    _reset(client, obj, LEARN_POSE)
    result = submit_and_wait(client, _goal(None, {"source": "learn", "pushes": args.N, "save_as": name}, False, args),
                             args.timeout)
    if not isinstance(result, GoalResult) or result.status != "succeeded":
        raise RuntimeError(f"learning on {obj} failed: {result}")


def _run_seed(client: Client, args, analytic: bool) -> list[dict]:
    """Learn on X with ``args.seed`` (unless analytic) and track every object in every setting."""
    runs = []
    # named for this study alone: another study running at the same time with the same store (other
    # seed, N or service config) replaced "study-X" between this one's goals
    tag = f"N{args.N}-s{args.seed}-{uuid.uuid4().hex[:6]}"
    if not analytic:
        _learn(client, "X", f"study-X-{tag}", args)
    for obj in args.objects:
        label = _object_fields(obj)[0]  # a spec file's object name
        if not analytic and any(SETTINGS[s][0] == "target" for s in args.settings):
            _learn(client, obj, f"study-{label}-{tag}", args)
        for setting in args.settings:
            source, update = SETTINGS[setting]
            model = f"study-X-{tag}" if source == "X" else f"study-{label}-{tag}"
            models = {"source": "model", "name": model}
            if analytic:
                model, models = "analytic", {"source": "analytic", "spec": _spec_data(obj)}
            _reset(client, obj, START_POSE)
            ref = ({"kind": "circle", "radius_m": args.radius} if args.reference == "circle"
                   else {"kind": "square", "side_m": args.side})
            res = submit_and_wait(client, _goal(ref, models, update, args), args.timeout)
            row = {"object": label, "setting": setting, "seed": args.seed, "model": model, "online_update": update}
            if analytic:
                row["controller"] = "analytic"
            if isinstance(res, GoalResult):
                row.update(status=res.status, reason=res.reason, mae_mm=res.mae_mm,
                           max_error_mm=res.max_error_mm, steps=res.steps, duration_s=round(res.duration_s, 1),
                           pose_source=res.pose_source, record=res.record)
            else:
                row.update(status="rejected", reason=res.reason)
            runs.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    return runs


def run(args) -> dict:
    tags = study_tag_map(args.objects, Path(args.runs)) if args.perception else None
    config = StackConfig(lockstep=True, object="X", perception=args.perception, camera=args.perception,
                         store_dir=args.store, runs_dir=args.runs, service_config=args.service_config, tags_file=tags,
                         extra_sim_args=shlex.split(args.sim_args))
    runs = []
    with Stack(config, echo=args.verbose) as stack:
        cli = argparse.Namespace(connect=stack.endpoint, prefix=config.prefix)
        with Client(cli) as client:
            _wait_pose(client, "X", (0.0, 0.0, 0.0))
            analytic = args.controller == "analytic"
            for seed in args.seeds:
                args.seed = seed
                runs += _run_seed(client, args, analytic)
    summary = summarise(runs, args.settings)
    shape = {"radius_m": args.radius} if args.reference == "circle" else {"side_m": args.side}
    out = {"study": "sim", "N": args.N, "Q": args.Q, "L": args.L, "reference": args.reference, **shape,
           "anchor": args.anchor,
           "pose_source": "perception" if args.perception else "truth", "service_config": args.service_config,
           "runs": runs, "summary": summary}
    if args.controller != "learned":
        out["controller"] = args.controller
    return out


def _seed_list(text: str) -> list[int]:
    return [int(v) for v in text.split(",") if v.strip()]


def summarise(runs: list[dict], settings: list[int]) -> dict:
    """Per setting over every object and seed (``#2``), and per object and setting (``B #2``): runs,
    completed (``"k/n"``), mean MAE over the completed runs, the worst max error of those, mean steps of
    all. An aborted run counts in ``completed`` and in the steps, never in a mean error."""
    def cell(rows: list[dict]) -> dict:
        done = [r for r in rows if r["status"] == "succeeded" and r.get("mae_mm") is not None]
        steps = [r["steps"] for r in rows if r.get("steps") is not None]
        return {"runs": len(rows), "completed": f"{len(done)}/{len(rows)}",
                "mean_mae_mm": round(statistics.fmean(r["mae_mm"] for r in done), 3) if done else None,
                "worst_max_error_mm": round(max(r["max_error_mm"] for r in done), 3) if done else None,
                "mean_steps": round(statistics.fmean(steps)) if steps else None}

    out = {f"#{s}": cell([r for r in runs if r["setting"] == s]) for s in settings}
    for obj in dict.fromkeys(r["object"] for r in runs):
        for s in settings:
            rows = [r for r in runs if r["object"] == obj and r["setting"] == s]
            if rows:
                out[f"{obj} #{s}"] = cell(rows)
    return out


def _parser() -> argparse.ArgumentParser:
    from unopush.client.options import LOG_LEVELS, Parser, add_alias

    p = Parser(prog="unopush study sim", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--objects", nargs="+", default=["A,B,C,D"],
                   help="built-in names and/or object spec files (e.g. DIR/*.json), comma or space separated")
    p.add_argument("--settings", default="1,2,3,4", type=lambda s: [int(v) for v in s.split(",") if v])
    p.add_argument("--pushes", dest="N", type=int, default=10, help="random pushes N to learn from (default 10)")
    add_alias(p, "--N", dest="N", type=int)
    p.add_argument("--samples", dest="Q", type=int, default=50, help="MPC rollouts Q (default 50)")
    add_alias(p, "--Q", dest="Q", type=int)
    p.add_argument("--horizon", dest="L", type=int, default=20, help="MPC horizon L (default 20)")
    add_alias(p, "--L", dest="L", type=int)
    p.add_argument("--seeds", "--seed", dest="seeds", default=[0], type=_seed_list,
                   help="seeds, comma separated (default 0): each learns its own model on X and runs every "
                   "object and setting, in turn, in one stack")
    p.add_argument("--radius-m", dest="radius", type=float, default=0.15, help="circle radius (default 0.15 m)")
    add_alias(p, "--radius", dest="radius", type=float)
    p.add_argument("--reference", choices=["circle", "square"], default="circle",
                   help="the reference every run tracks (default circle)")
    p.add_argument("--side-m", dest="side", type=float, default=0.2, help="square side (default 0.2 m)")
    p.add_argument("--anchor", choices=["auto", "object"], default="auto",
                   help="the circle anchored at the object (its centre radius to the object's left), or (auto, "
                   "default) turned about the object to keep the largest margin to the workspace edge")
    p.add_argument("--perception", action="store_true", help="poses from the C++ sidecar on rendered frames")
    p.add_argument("--timeout-s", dest="timeout", type=float, default=900.0, help="per goal (default 900 s)")
    add_alias(p, "--timeout", dest="timeout", type=float)
    p.add_argument("--service-config", help="ServiceConfig JSON for the service, e.g. "
                   '{"loop": {"rollout_precision": "float64"}} in a file')
    p.add_argument("--sim-args", default="", help='more options for `unopush sim`, in one string, e.g. '
                   '"--speed-limit-mps 0.25" (with a service config whose travel_speed_mps is above 0.1)')
    p.add_argument("--controller", choices=("learned", "analytic"), default="learned",
                   help="learned GP models (default) or the analytic model of each object's spec")
    p.add_argument("--store", default="runs/study-models")
    p.add_argument("--runs", default="runs/study")
    p.add_argument("--json", action="store_true")
    p.add_argument("--log-level", type=str.upper, choices=LOG_LEVELS, default="WARNING",
                   help="INFO or DEBUG echo the children's logs (default WARNING: quiet)")
    p.add_argument("-v", "--verbose", dest="log_level", action="store_const", const="DEBUG",
                   help="the same as --log-level DEBUG")
    return p


def main(argv: list[str]) -> int:
    p = _parser()
    args = p.parse_args(argv)
    args.objects = [o for item in args.objects for o in item.split(",") if o]
    if any(s not in SETTINGS for s in args.settings):
        p.error("settings are 1..4")
    from pathlib import Path

    args.verbose = args.log_level in ("DEBUG", "INFO")
    args.store, args.runs = Path(args.store), Path(args.runs)
    print(json.dumps(run(args)))
    return 0
