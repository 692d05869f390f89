"""The paper's studies as cell lists (``unopush study NAME``), with the paper's numbers to compare with.

Each study gives its full cell list, its ``--quick`` list (one seed, a few cells, ≤ 10 min here), the
columns its table groups rows by (over objects and seeds) and the paper's value for a group, if any.
``clutter`` and ``tool`` run in a changed scene (a cell's ``scene``: extra ``unopush sim`` arguments,
``unopush.bench.study_scenes``); they have no paper numbers.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

from unopush.bench.study_cells import Cell

CIRCLE = {"kind": "circle", "radius_m": 0.15}
SQUARE = {"kind": "square", "side_m": 0.3}
LETTERS = ("R", "I", "C", "E")
OBJECTS = ("A", "B", "C", "D")

# Copied from the paper (its numbers as summarised for the project; the project does not read that file).
# Paper, table "average MAE over objects A-D, L = 20, Q = 50" (mm): {(setting, N): MAE}.
PAPER_SETTINGS = {
    (1, 5): 7.39, (2, 5): 6.36, (3, 5): 7.16, (4, 5): 6.26,
    (1, 10): 8.28, (2, 10): 5.53, (3, 10): 6.88, (4, 10): 5.13,
    (1, 20): 9.12, (2, 20): 5.96, (3, 20): 5.88, (4, 20): 4.94,
    (1, 50): 10.52, (2, 50): 6.77, (3, 50): 4.23, (4, 50): 3.73,
}
# Paper, table "MPC study, setting #2, N = 10, average MAE" (mm): {(Q, L): MAE}.
PAPER_MPC = {
    (0, 5): 10.28, (0, 10): 10.57, (0, 20): 10.68,
    (10, 5): 9.45, (10, 10): 7.59, (10, 20): 6.60,
    (20, 5): 8.39, (20, 10): 6.11, (20, 20): 5.64,
    (50, 5): 6.97, (50, 10): 5.73, (50, 20): 5.02,
    (200, 5): 6.22, (200, 10): 5.30, (200, 20): 4.71,
}
# Paper, comparison table (mm): UNO Push at 50 mm/s; Bauza et al. 2018 beside it (analytical, data-driven
# with 5000 points; the circle's at 20 mm/s, the square's at 50 mm/s).
PAPER_BASELINE = {"circle": 5.87, "square": 5.42}
BAUZA_2018 = {"circle": {"analytical": 2.89, "data-driven (5000 points)": 6.53},
              "square": {"analytical": 4.95, "data-driven (5000 points)": 6.60}}


@dataclass(frozen=True)
class Study:
    name: str
    summary: str
    group_by: tuple[str, ...]                          # row columns a table line groups over objects and seeds
    cells: Callable[[list[str], list[int]], list[Cell]]  # (objects, seeds) -> the full cell list
    quick: Callable[[list[str]], list[Cell]]            # (objects) -> the --quick cell list, seed 0
    quick_text: str
    paper: Callable[[dict], float | None] = lambda key: None  # a group's key columns -> the paper's MAE
    default_objects: tuple[str, ...] = OBJECTS
    place: Callable[[Cell], Cell] = lambda cell: cell      # a cell completed once its seed is known (its scene)
    extra: Callable[[list[dict]], dict] | None = None      # a group's rows -> more table columns
    run_columns: tuple[str, ...] = ()                      # a per-run table in the markdown with these columns


def _settings_cells(objects, seeds):
    return [Cell(o, s, n, 50, 20, CIRCLE, seed) for seed in seeds for n in (5, 10, 20, 50) for o in objects
            for s in (1, 2, 3, 4)]


def _mpc_cells(objects, seeds):
    return [Cell(o, 2, 10, q, horizon, CIRCLE, seed) for seed in seeds for q in (0, 10, 20, 50, 200)
            for horizon in (5, 10, 20) for o in objects]


def _baseline_cells(objects, seeds):
    return [Cell(o, 2, 10, 50, 20, ref, seed) for seed in seeds for ref in (CIRCLE, SQUARE) for o in objects]


def _letter_cells(objects, seeds):
    return [Cell(o, 2, 10, 50, 20, {"kind": "letter", "letter": x}, seed) for seed in seeds for x in LETTERS
            for o in objects]


def _generalise_cells(objects, seeds):
    return [Cell(o, 2, 10, 50, 20, CIRCLE, seed) for seed in seeds for o in objects]


# `tool`: the models learned with the bare rod, then tracked with these held at its tip (sim/unopush_sim/tool.py);
# "" is the bare rod itself, for comparison
TOOLS = ("", "box:0.04x0.02x0.03", "cylinder:0.03x0.03")
QUICK_TOOLS = ("", "box:0.04x0.02x0.03")
BARE_ROD = "rod (no tool)"
CLUTTER_RUN_COLUMNS = ("object", "seed", "status", "mae_mm", "max_error_mm", "obstacles_touched", "obstacles_moved",
                       "first_contact_s", "max_dev_after_contact_mm", "end_dev_mm", "recovered")


def scene_label(scene) -> str:
    """A table label of a cell's scene: the tool's text (the bare rod without one), or how many obstacles."""
    scene = list(scene or ())
    if "--tool" in scene:
        return scene[scene.index("--tool") + 1]
    n = scene.count("--obstacle")
    return f"{n} obstacles" if n else BARE_ROD


def _tool_cells(objects, seeds, tools=TOOLS):
    return [Cell(o, 2, 10, 50, 20, CIRCLE, seed, ("--tool", t) if t else ()) for seed in seeds for t in tools
            for o in objects]


def _clutter_place(cell: Cell) -> Cell:
    """The seed's obstacle layout on the cell's reference (study_scenes.clutter_scene)."""
    from unopush.bench.study_scenes import clutter_scene

    return replace(cell, scene=clutter_scene(cell.seed, cell.reference))


def _mean(rows: list[dict], column: str) -> float | None:
    values = [r[column] for r in rows if r.get(column) is not None]
    return round(sum(values) / len(values), 3) if values else None


def _clutter_extra(rows: list[dict]) -> dict:
    return {"mean_max_error_mm": _mean(rows, "max_error_mm"),
            "mean_max_dev_after_contact_mm": _mean(rows, "max_dev_after_contact_mm"),
            "runs_with_contact": sum(bool(r.get("obstacles_touched")) for r in rows),
            "recovered": sum(bool(r.get("recovered")) for r in rows)}


def _tool_extra(rows: list[dict]) -> dict:
    return {"mean_max_error_mm": _mean(rows, "max_error_mm")}


STUDIES: dict[str, Study] = {s.name: s for s in (
    Study("settings", "settings #1-#4 x N in {5,10,20,50}, 0.15 m circle, L=20, Q=50 (the paper's first table)",
          ("setting", "N"), _settings_cells,
          lambda objs: [Cell(objs[0], s, 10, 50, 20, CIRCLE) for s in (1, 2)],
          "#1 and #2 at N=10 on the first object (A)",
          lambda k: PAPER_SETTINGS.get((k["setting"], k["N"]))),
    Study("mpc", "Q in {0,10,20,50,200} x L in {5,10,20}, setting #2, N=10 (the paper's second table)",
          ("Q", "L"), _mpc_cells,
          lambda objs: [Cell(objs[0], 2, 10, q, horizon, CIRCLE) for q, horizon in ((0, 20), (50, 5), (50, 20))],
          "(Q, L) = (0, 20), (50, 5), (50, 20) on the first object (A)",
          lambda k: PAPER_MPC.get((k["Q"], k["L"]))),
    Study("baseline", "circle r=0.15 m and square 0.3 m side at 50 mm/s, setting #2 (the comparison table)",
          ("shape",), _baseline_cells,
          lambda objs: [Cell(objs[0], 2, 10, 50, 20, ref) for ref in (CIRCLE, SQUARE)],
          "the circle and the square on the first object (A)",
          lambda k: PAPER_BASELINE.get(k["shape"])),
    Study("letters", "letters R, I, C, E on each object, setting #2, N=10 (the paper shows them, no numbers)",
          ("object", "shape"), _letter_cells,
          lambda objs: [Cell(objs[0], 2, 10, 50, 20, {"kind": "letter", "letter": x}) for x in ("I", "C")],
          "letters I and C on the first object (A)"),
    Study("generalise", "the setting-#2 circle (N=10, Q=50, L=20) over a list or folder of object specs",
          ("object",), _generalise_cells,
          lambda objs: [Cell(o, 2, 10, 50, 20, CIRCLE) for o in objs[:2]],
          "the first two objects given"),
    Study("clutter", "setting #2 circle (N=10, Q=50, L=20), 4 loose obstacles: 2 on the path ahead, 2 beside it",
          ("object",), _generalise_cells,
          lambda objs: [Cell(o, 2, 10, 50, 20, CIRCLE) for o in objs[:2]],
          "the first two objects (A, B), the layout of the first seed",
          place=_clutter_place, extra=_clutter_extra, run_columns=CLUTTER_RUN_COLUMNS),
    Study("tool", "setting #2 circle (N=10, Q=50, L=20) through a box or cylinder held at the rod's tip (unmodelled)",
          ("tool", "object"), _tool_cells,
          lambda objs: _tool_cells(objs[:2], [0], QUICK_TOOLS),
          "the first two objects (A, B), the bare rod and the 4x2x3 cm box",
          extra=_tool_extra, run_columns=("object", "tool", "status", "mae_mm", "max_error_mm", "steps")),
)}
NOT_BUILT: dict[str, str] = {}


def shape_of(reference: dict) -> str:
    """A reference's table label: ``circle``, ``square`` or the letter."""
    return reference.get("letter") or reference["kind"]
