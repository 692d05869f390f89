"""Study cells in a changed scene: loose obstacles on the path (``clutter``) or a tool held by the
pusher (``tool``); docs/studies.md.

A cell's ``scene`` is the extra ``unopush sim`` arguments of its stack (``--obstacle ...``, ``--tool
...``). The models are learned as in every study, on X from N random pushes, but on a plain stack
(no obstacle, no tool): then a stack per scene, sharing the model store, tracks with them. So the
obstacles never disturb the learning and the tool is unmodelled: the models were learned with the
bare rod.

A clutter run also reports, from the sim's ground truth: which obstacles the object touched (the sim
notes the sim time of the object's first contact with each, ``detail.obstacles`` of its status), and
the object's distance to the reference path (the nearest point of the polyline) after the first
contact, at most and over the run's last second: ``recovered`` is a completed run that ends within
``RECOVERED_MM`` of the path.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from unopush.bench import study_sim
from unopush.bench.study_cells import Cell, CellRunner, StackOptions, cell_row
from unopush.bench.study_stacks import LIVE, study_stack
from unopush.client.common import Client
from unopush.stack.supervisor import Stack, StackConfig

RECOVERED_MM = 5.0          # a run ending within this of the path recovered from its bumps
END_WINDOW_S = 1.0          # "the end of the run": its last second of poses
OBSTACLE_MASS_KG = (0.05, 0.2)
OBSTACLE_SIZE_M = (0.03, 0.05)
NEAR_OFFSET_M = (0.07, 0.12)     # a near obstacle's distance beside the path (either side)
MIN_GAP_M = 0.07                 # between obstacle centres
START_CLEAR_M = 0.17             # from the object's start: B's half length 0.1 m plus an obstacle
STATUS_WAIT_S = 1.5              # the sim's status is a heartbeat of 1 s (wall): wait for one after the goal


def reference_points(reference: dict) -> np.ndarray:
    """The reference the service tracks from the study's start pose (anchor auto, the sim's default
    workspace), (n, 2) table frame: the same function the service calls."""
    from unopush_sim.config import REACH_WORKSPACE

    from unopush.protocol import Goal
    from unopush.service.references import build_reference

    goal = Goal(goal_id="layout", reference=reference, anchor="auto", models={"source": "model", "name": "layout"})
    return build_reference(goal, np.array(study_sim.START_POSE), REACH_WORKSPACE).points[:, :2]


def clutter_scene(seed: int, reference: dict, on_path: int = 2, near_path: int = 2) -> tuple[str, ...]:
    """``--obstacle`` arguments of a seeded layout: ``on_path`` obstacles centred on the reference ahead
    (between 20 % and 80 % of its length), ``near_path`` beside it (NEAR_OFFSET_M to either side), each
    a box or an upright cylinder of OBSTACLE_SIZE_M and OBSTACLE_MASS_KG, none near the start or another."""
    from unopush_sim.obstacle_spec import obstacle_text

    ref = reference_points(reference)
    rng = np.random.default_rng(seed)
    placed: list[np.ndarray] = []
    args: list[str] = []
    for near in [False] * on_path + [True] * near_path:
        for _ in range(1000):
            i = int(rng.integers(int(0.2 * len(ref)), int(0.8 * len(ref))))
            tangent = ref[min(i + 1, len(ref) - 1)] - ref[max(i - 1, 0)]
            normal = np.array([-tangent[1], tangent[0]]) / np.hypot(*tangent)
            side = float(rng.uniform(*NEAR_OFFSET_M)) * (1 if rng.random() < 0.5 else -1) if near else 0.0
            xy = ref[i] + side * normal
            if np.hypot(*(xy - study_sim.START_POSE[:2])) > START_CLEAR_M and \
                    all(np.hypot(*(xy - q)) > MIN_GAP_M for q in placed):
                break
        placed.append(xy)
        size = rng.uniform(*OBSTACLE_SIZE_M, 3).round(3)
        kind, dims = ("box", tuple(size)) if rng.random() < 0.5 else ("cylinder", (size[0], size[2]))
        pose = (float(xy[0]), float(xy[1]), float(rng.uniform(-math.pi, math.pi)))
        args += ["--obstacle", obstacle_text(kind, dims, round(float(rng.uniform(*OBSTACLE_MASS_KG)), 3), pose)]
    return tuple(args)


def tool_scene(tool: str) -> tuple[str, ...]:
    return ("--tool", tool)


def path_distance_m(points_xy: np.ndarray, path_xy: np.ndarray) -> np.ndarray:
    """Each point's distance (m) to the polyline ``path_xy`` (its nearest segment)."""
    a, b = path_xy[:-1], path_xy[1:]
    ab = b - a
    t = np.clip(np.einsum("psk,sk->ps", points_xy[:, None, :] - a[None], ab) / np.maximum((ab * ab).sum(1), 1e-18),
                0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points_xy[:, None, :] - nearest, axis=2).min(axis=1)


def deviation_after_contact(poses: list[dict], first_contact_s: float | None, path_xy: np.ndarray,
                            end_window_s: float = END_WINDOW_S) -> dict:
    """From the run's poses (``stamp_s``, ``x``, ``y``): the largest distance to the path after the first
    contact (mm; None without a contact) and the mean over the last ``end_window_s`` (mm)."""
    if not poses:
        return {"max_dev_after_contact_mm": None, "end_dev_mm": None}
    stamps = np.array([q["stamp_s"] for q in poses])
    dist_mm = 1000.0 * path_distance_m(np.array([[q["x"], q["y"]] for q in poses]), path_xy)
    after = dist_mm[stamps >= first_contact_s] if first_contact_s is not None else np.array([])
    end = dist_mm[stamps >= stamps[-1] - end_window_s]
    return {"max_dev_after_contact_mm": round(float(after.max()), 3) if after.size else None,
            "end_dev_mm": round(float(end.mean()), 3)}


def _sim_obstacles(client: Client) -> list[dict]:
    """The obstacles of the sim's latest status heartbeat (``detail.obstacles``)."""
    time.sleep(STATUS_WAIT_S)
    for raw in client.get(client.keys.status("endpoint"), timeout_s=3.0):
        return json.loads(raw).get("detail", {}).get("obstacles", [])
    return []


def clutter_metrics(row: dict, obstacles: list[dict], path_xy: np.ndarray) -> dict:
    """The clutter columns of a finished run's row (its record's poses and the sim's obstacle notes)."""
    from unopush.service.record_reader import read_record

    goal_poses: list[dict] = []
    if row.get("record"):
        goal_poses = read_record(Path(row["record"]) / "run.mcap").json_messages.get("/object/pose/detail", [])
    start = goal_poses[0]["stamp_s"] if goal_poses else 0.0
    times = [o["first_contact_s"] for o in obstacles if o.get("first_contact_s") is not None
             and o["first_contact_s"] >= start]
    first = min(times) if times else None
    dev = deviation_after_contact(goal_poses, first, path_xy)
    done = row.get("status") == "succeeded"
    return {"obstacles_touched": len(times), "obstacles_moved": sum(o.get("moved_m", 0.0) > 0.005 for o in obstacles),
            "first_contact_s": None if first is None else round(first - start, 2), **dev,
            "recovered": bool(done and dev["end_dev_mm"] is not None and dev["end_dev_mm"] <= RECOVERED_MM)}


def _aborted(cell: Cell, reason: str) -> dict:
    row = cell_row(cell, study_sim._object_fields(cell.object)[0])
    row.update(status="aborted", reason=reason, mae_mm=None)
    return row


def _stack(opts: StackOptions, scene: tuple[str, ...]):
    """A started stack for the scene, registered for interrupts (``study_stacks``)."""
    return study_stack(StackConfig(lockstep=True, object="X", perception=opts.perception, camera=opts.perception,
                                   store_dir=opts.store, runs_dir=opts.runs, extra_sim_args=list(scene),
                                   tags_file=opts.tags_file, service_config=opts.service_config),
                       echo=opts.verbose)


def _client(stack: Stack) -> Client:
    return Client(argparse.Namespace(connect=stack.endpoint, prefix=StackConfig().prefix))


def _learn_plain(cells: list[Cell], opts: StackOptions) -> tuple[set, dict[int, str]]:
    """Every model the cells need, learned on a plain stack: (learned keys, {cell index: why not})."""
    failed: dict[int, str] = {}
    with _stack(opts, ()) as stack, _client(stack) as client:
        study_sim._wait_pose(client, "X", (0.0, 0.0, 0.0))
        runner = CellRunner(client, opts)
        for i, cell in enumerate(cells):
            try:
                runner.model_name(cell, study_sim._object_fields(cell.object)[0])
            except (RuntimeError, TimeoutError, OSError) as exc:
                failed[i] = f"learning: {exc}"
    return runner.learned, failed


def _run_scene(cells: list[tuple[int, Cell]], learned: set, opts: StackOptions, rows: dict[int, dict],
               on_row: Callable[[dict], None]) -> None:
    scene = cells[0][1].scene
    clutter = "--obstacle" in scene
    path = reference_points(cells[0][1].reference) if clutter else None
    # the sim starts with X at the study's start pose: at the table's centre it could overlap an obstacle
    start = [f"{v:g}" for v in study_sim.START_POSE]
    with _stack(opts, ("--pose", *start, *scene)) as stack, _client(stack) as client:
        study_sim._wait_pose(client, "X", study_sim.START_POSE)
        runner = CellRunner(client, opts)
        runner.learned = set(learned)
        for i, cell in cells:
            LIVE.check()
            row = runner.run(cell)
            if clutter and row.get("status") != "aborted":
                row.update(clutter_metrics(row, _sim_obstacles(client), path))
            rows[i] = row
            on_row(row)


def run_scene_cells(cells: list[Cell], opts: StackOptions, on_row: Callable[[dict], None]) -> list[dict]:
    """Rows of ``cells`` in their order: the models learned on a plain stack, then one stack per scene.
    A stack that fails aborts its cells (rows with the reason), as in ``study_cells.run_cells``."""
    rows: dict[int, dict] = {}
    try:
        learned, failed = _learn_plain(cells, opts)
    except Exception as exc:  # noqa: BLE001 - the stack failed: every cell is reported, not lost
        learned, failed = set(), {i: f"learning stack: {exc}" for i in range(len(cells))}
    for i, why in failed.items():
        rows[i] = _aborted(cells[i], why)
        on_row(rows[i])
    scenes: dict[tuple[str, ...], list[tuple[int, Cell]]] = {}
    for i, cell in enumerate(cells):
        if i not in rows:
            scenes.setdefault(cell.scene, []).append((i, cell))
    for group in scenes.values():
        try:
            _run_scene(group, learned, opts, rows, on_row)
        except Exception as exc:  # noqa: BLE001 - as above
            for i, cell in group:
                if i not in rows:
                    rows[i] = _aborted(cell, f"stack: {exc}")
                    on_row(rows[i])
    return [rows[i] for i in range(len(cells))]
