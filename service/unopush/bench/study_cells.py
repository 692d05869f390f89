"""Run a list of study cells on one lockstep stack and return one row per cell.

A cell is one goal of a named study (``unopush study NAME``): an object (built-in name or spec file), a
setting (#1..#4, docs/studies.md), N random pushes to learn from, the MPC's Q and L, a reference and a
seed. The stack, resets, goals and learning are those of ``unopush study sim``
(``unopush.bench.study_sim``); this module only adds the cell list, a per-stack cache of learned
models (one learning per object, N and seed) and rows for cells that could not run, so an aborted run
is counted instead of lost.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from unopush.bench import study_sim
from unopush.bench.study_stacks import LIVE, study_stack
from unopush.client.common import Client
from unopush.client.goals import submit_and_wait
from unopush.protocol import GoalResult
from unopush.stack.supervisor import StackConfig


@dataclass(frozen=True)
class Cell:
    object: str                      # built-in name or spec file
    setting: int                     # 1..4 (study_sim.SETTINGS)
    N: int
    Q: int
    L: int
    reference: dict = field(default_factory=lambda: {"kind": "circle", "radius_m": 0.15})
    seed: int = 0
    scene: tuple[str, ...] = ()      # extra `unopush sim` arguments (obstacles, a tool: study_scenes)

    def label(self) -> str:
        ref = self.reference
        shape = ref.get("letter") or ref.get("radius_m") or ref.get("side_m") or ""
        scene = f" {' '.join(self.scene)}" if self.scene else ""
        return f"{Path(self.object).stem} #{self.setting} N={self.N} Q={self.Q} L={self.L} {ref['kind']} {shape} " \
               f"seed {self.seed}{scene}"


@dataclass
class StackOptions:
    perception: bool = False
    store: Path = Path("runs/study-models")
    runs: Path = Path("runs/study")
    timeout_s: float = 900.0
    anchor: str = "auto"
    verbose: bool = False
    tags_file: Path | None = None  # the sidecar's tag map (study_tags.study_tag_map); None: the default map
    service_config: Path | None = None  # ServiceConfig JSON for every run's service (docs/service.md)


def cell_row(cell: Cell, label: str) -> dict:
    """The row's identifying columns: the cell with the object's name (a spec file's ``name``)."""
    row = asdict(cell)
    row["object"], row["object_arg"] = label, cell.object
    if cell.scene:
        row["scene"] = list(cell.scene)
    else:
        del row["scene"]  # the plain scene: the rows of the other studies as before
    return row


def _goal_args(cell: Cell, opts: StackOptions) -> argparse.Namespace:
    """The namespace study_sim's goal and learning helpers read."""
    return argparse.Namespace(N=cell.N, Q=cell.Q, L=cell.L, seed=cell.seed, anchor=opts.anchor, timeout=opts.timeout_s)


class CellRunner:
    """Runs cells on an open stack's client, learning each needed model once."""

    def __init__(self, client: Client, opts: StackOptions):
        self.client, self.opts = client, opts
        self.learned: set[tuple[str, int, int]] = set()

    def model_name(self, cell: Cell, label: str) -> str:
        source = study_sim.SETTINGS[cell.setting][0]
        learn_on, learn_label = ("X", "X") if source == "X" else (cell.object, label)
        name = f"study-{learn_label}-N{cell.N}-s{cell.seed}"
        key = (learn_on, cell.N, cell.seed)
        if key not in self.learned:
            study_sim._learn(self.client, learn_on, name, _goal_args(cell, self.opts))
            self.learned.add(key)
        return name

    def run(self, cell: Cell) -> dict:
        label = study_sim._object_fields(cell.object)[0]
        row = cell_row(cell, label)
        update = study_sim.SETTINGS[cell.setting][1]
        try:
            model = self.model_name(cell, label)
            study_sim._reset(self.client, cell.object, study_sim.START_POSE)
            goal = study_sim._goal(cell.reference, {"source": "model", "name": model}, update,
                                   _goal_args(cell, self.opts))
            res = submit_and_wait(self.client, goal, self.opts.timeout_s)
        except (RuntimeError, TimeoutError, OSError) as exc:
            row.update(status="aborted", reason=str(exc), mae_mm=None)
            return row
        if isinstance(res, GoalResult):
            row.update(model=model, status=res.status, reason=res.reason, mae_mm=res.mae_mm,
                       max_error_mm=res.max_error_mm, steps=res.steps, duration_s=round(res.duration_s, 1),
                       pose_source=res.pose_source, record=res.record)
        else:
            row.update(status="rejected", reason=getattr(res, "reason", str(res)), mae_mm=None)
        return row


def run_cells(cells: list[Cell], opts: StackOptions, on_row: Callable[[dict], None] = lambda row: None) -> list[dict]:
    """Start one lockstep stack (its own free router port), run ``cells`` in order, stop it; one row per cell.

    A stack that fails to start or dies aborts the cells not yet run: they come back as ``aborted`` rows.
    Cells with a ``scene`` (obstacles, a tool) go to ``study_scenes``: models learned on a plain stack,
    then a stack per scene."""
    if any(cell.scene for cell in cells):
        from unopush.bench.study_scenes import run_scene_cells

        return run_scene_cells(cells, opts, on_row)
    rows: list[dict] = []
    config = StackConfig(lockstep=True, object="X", perception=opts.perception, camera=opts.perception,
                         store_dir=opts.store, runs_dir=opts.runs, tags_file=opts.tags_file,
                         service_config=opts.service_config)
    try:
        with study_stack(config, echo=opts.verbose) as stack:
            cli = argparse.Namespace(connect=stack.endpoint, prefix=config.prefix)
            with Client(cli) as client:
                study_sim._wait_pose(client, "X", (0.0, 0.0, 0.0))
                runner = CellRunner(client, opts)
                for cell in cells:
                    LIVE.check()
                    rows.append(runner.run(cell))
                    on_row(rows[-1])
    except Exception as exc:  # noqa: BLE001 - any stack failure: the remaining cells are reported, not lost
        for cell in cells[len(rows):]:
            row = cell_row(cell, study_sim._object_fields(cell.object)[0])
            row.update(status="aborted", reason=f"stack: {exc}", mae_mm=None)
            rows.append(row)
            on_row(row)
    return rows
