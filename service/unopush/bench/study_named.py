"""`unopush study NAME [--quick] [--seeds 0,1,2] [--objects A,B,C,D | SPEC.json | DIR ...] [--only KEY=V1,V2 ...]
[--perception] [--jobs N] [--out DIR] [--service-config FILE] [--json]`: one of the paper's studies on the PyBullet
simulation, end to end.

Studies (cells in docs/studies.md; every goal as in ``unopush study sim``: lockstep stack, models learned
on X or on the target from N random pushes, the object reset to the same start pose):

{studies}

``--quick`` runs one seed (the first of ``--seeds``) and a few cells:

{quick}

{not_built}
Progress (runs done / total, ETA) goes to stderr. ``--out DIR`` (default runs/studies) receives
``NAME.json`` (rows and table), ``NAME.md`` (our table beside the paper's numbers) and ``NAME.png``
(``letters`` also ``NAME-paths.png``, the runs' reference vs actual); every run's record stays under
``DIR/runs``. Every table line carries ``runs`` and ``completed``: the mean MAE is over completed runs
and a run that failed or aborted is listed, never dropped silently. ``--only setting=1,2 N=5,50`` keeps the
cells whose columns take those values (of the full or the quick list). ``--jobs N`` runs N stacks at once
(each on its own free router port, its own model store), the cells split by learned model; lockstep
keeps every run deterministic. With ``--json`` the JSON is the last stdout line.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

from unopush.bench import study_figures, study_report
from unopush.bench.study_cells import Cell, StackOptions, run_cells
from unopush.bench.study_defs import NOT_BUILT, STUDIES, Study
from unopush.bench.study_stacks import LIVE
from unopush.bench.study_tags import study_tag_map
from unopush.service.model_store import atomic_write_bytes

__doc__ = __doc__.format(
    studies="\n".join(f"  {s.name:<11} {s.summary}" for s in STUDIES.values()),
    quick="\n".join(f"  {s.name:<11} {s.quick_text}" for s in STUDIES.values()),
    not_built="Not built: " + ", ".join(f"{k} ({v})" for k, v in NOT_BUILT.items()) + ".\n" if NOT_BUILT else "")


class Progress:
    """Runs done / total with an ETA on stderr: one rewritten line on a terminal, plain lines otherwise."""

    def __init__(self, total: int, stream=None, clock=time.monotonic):
        # sys.stderr looked up now, not at import: a test harness may have swapped (and closed) it since
        stream = sys.stderr if stream is None else stream
        self.total, self.done, self.stream, self.clock = total, 0, stream, clock
        self.start, self.lock = clock(), threading.Lock()
        self.tty = getattr(stream, "isatty", lambda: False)()

    def row(self, row: dict) -> None:
        with self.lock:
            self.done += 1
            mae = "–" if row.get("mae_mm") is None else f"{row['mae_mm']:.2f}"
            text = f"{study_report.eta_text(self.done, self.total, self.clock() - self.start)}  " \
                   f"[{row['object']} {row.get('status')} MAE {mae}]"
            end = "" if self.tty and self.done < self.total else "\n"
            print(("\r\033[K" if self.tty else "") + text, end=end, file=self.stream, flush=True)


def split_cells(cells: list[Cell], jobs: int) -> list[list[int]]:
    """Cell indices per worker: cells sharing a learned model (seed, N) stay together (one learning), the
    groups dealt largest first to the least loaded worker; empty workers are dropped. With fewer groups
    than workers the largest group is halved until every worker has one (`generalise` over one seed is a
    single group): each half then learns the same model on its own stack, which lockstep makes
    identical, and costs one learning more instead of leaving a stack idle."""
    by_model: dict[tuple[int, int], list[int]] = {}
    for i, c in enumerate(cells):
        by_model.setdefault((c.seed, c.N), []).append(i)
    groups = list(by_model.values())
    while len(groups) < jobs and max(len(g) for g in groups) > 1:
        largest = groups.pop(max(range(len(groups)), key=lambda k: len(groups[k])))
        half = (len(largest) + 1) // 2
        groups += [largest[:half], largest[half:]]
    workers: list[list[int]] = [[] for _ in range(max(1, jobs))]
    for group in sorted(groups, key=len, reverse=True):
        min(workers, key=len).extend(group)
    return [sorted(w) for w in workers if w]


def run_study(cells: list[Cell], opts: StackOptions, jobs: int = 1, progress: Progress | None = None) -> list[dict]:
    """Rows of ``cells`` in their order, run on ``jobs`` stacks at once (each its own model store)."""
    progress = progress or Progress(len(cells))
    parts = split_cells(cells, jobs)
    rows: list[dict | None] = [None] * len(cells)

    def work(w: int, indices: list[int]) -> None:
        store = opts.store / f"w{w}" if len(parts) > 1 else opts.store
        part = StackOptions(**{**vars(opts), "store": store})
        for i, row in zip(indices, run_cells([cells[i] for i in indices], part, progress.row), strict=True):
            rows[i] = row

    LIVE.reset()
    pool = ThreadPoolExecutor(max_workers=len(parts))
    try:
        for f in [pool.submit(work, w, idx) for w, idx in enumerate(parts)]:
            f.result()
    except BaseException:  # Ctrl-C or SIGTERM (main thread only): stop the workers' stacks, then drain
        LIVE.stop_all()
        raise
    finally:
        pool.shutdown(wait=True)
    return rows  # type: ignore[return-value]


def write_outputs(study: Study, rows: list[dict], meta: dict, out: Path) -> dict:
    """``NAME.json``, ``NAME.md`` and the figures in ``out``, each written atomically; returns the JSON."""
    table = study_report.summarise(study, rows)
    result = {"study": study.name, **meta, "table": table, "rows": rows}
    atomic_write_bytes(out / f"{study.name}.json", json.dumps(result, indent=1).encode())
    atomic_write_bytes(out / f"{study.name}.md", study_report.markdown(study, table, rows, meta).encode())
    atomic_write_bytes(out / f"{study.name}.png", study_figures.mae_png(study.name, table, study.group_by))
    if study.name == "letters" and (paths := study_figures.letters_png(rows)) is not None:
        atomic_write_bytes(out / f"{study.name}-paths.png", paths)
    return result


def _objects(items: list[str]) -> list[str]:
    """Names and spec files, comma or space separated; a folder stands for its ``*.json`` files, sorted."""
    found = []
    for item in (o for raw in items for o in raw.split(",") if o):
        path = Path(item)
        found += sorted(str(p) for p in path.glob("*.json")) if path.is_dir() else [item]
    return found


CELL_FILTER_KEYS = ("setting", "N", "Q", "L")


def parse_only(items: list[str]) -> dict[str, set[int]]:
    """``--only KEY=V1,V2 ...`` as ``{KEY: {V1, V2}}``; KEY one of ``CELL_FILTER_KEYS``, the values integers.
    Raises ValueError with the offending item."""
    only: dict[str, set[int]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        if not sep or key not in CELL_FILTER_KEYS:
            raise ValueError(f"--only takes KEY=V1,V2 with KEY one of {', '.join(CELL_FILTER_KEYS)}: {item!r}")
        try:
            only.setdefault(key, set()).update(int(v) for v in values.split(",") if v)
        except ValueError:
            raise ValueError(f"--only values are integers: {item!r}") from None
        if not only[key]:
            raise ValueError(f"--only names no value: {item!r}")
    return only


def only_cells(cells: list[Cell], only: dict[str, set[int]]) -> list[Cell]:
    """The cells whose every ``only`` column is one of its values, in their order."""
    return [c for c in cells if all(getattr(c, key) in values for key, values in only.items())]


def _parser(name: str) -> argparse.ArgumentParser:
    from unopush.client.options import LOG_LEVELS, Parser

    p = Parser(prog=f"unopush study {name}", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="one seed, a few cells (listed above)")
    p.add_argument("--seeds", default="0,1,2", type=lambda s: [int(v) for v in s.split(",") if v],
                   help="comma list (default 0,1,2)")
    p.add_argument("--objects", nargs="+", help="built-in names, spec files or folders of them (default A,B,C,D; "
                   "generalise needs them)")
    p.add_argument("--only", nargs="+", default=[], metavar="KEY=V1,V2",
                   help="keep the cells whose KEY (setting, N, Q or L) is one of the values, e.g. "
                   "--only setting=1,2 N=5,50 (the paper's value is still printed beside each line)")
    p.add_argument("--perception", action="store_true", help="poses from the C++ sidecar on rendered frames")
    p.add_argument("--jobs", type=int, default=1, help="stacks run at once (default 1)")
    p.add_argument("--out", type=Path, default=Path("runs/studies"), help="output folder (default runs/studies)")
    p.add_argument("--timeout-s", dest="timeout", type=float, default=900.0, help="per goal (default 900 s)")
    p.add_argument("--service-config", type=Path, help="ServiceConfig JSON for every run's service (docs/service.md), "
                   'e.g. {"controller": {"execution": {"fast_approach_same_line": true}}} to measure an option')
    p.add_argument("--json", action="store_true", help="print the study's JSON as the last stdout line")
    p.add_argument("--log-level", type=str.upper, choices=LOG_LEVELS, default="WARNING",
                   help="INFO or DEBUG echo the children's logs (default WARNING: quiet)")
    return p


def main(name: str, argv: list[str]) -> int:
    study = STUDIES[name]
    p = _parser(name)
    a = p.parse_args(argv)
    if a.jobs < 1 or not a.seeds:
        p.error("--jobs is at least 1 and --seeds names at least one seed")
    if name == "generalise" and not a.objects:
        p.error("generalise needs --objects (spec files or a folder of them)")
    objects = _objects(a.objects) if a.objects else list(study.default_objects)
    seeds = a.seeds[:1] if a.quick else a.seeds
    cells = study.quick(objects) if a.quick else study.cells(objects, seeds)
    cells = [replace(c, seed=seeds[0]) for c in cells] if a.quick else cells
    try:
        only = parse_only(a.only)
    except ValueError as e:
        p.error(str(e))
    cells = [study.place(c) for c in only_cells(cells, only)]
    if not cells:
        p.error("--only leaves no cell of this study")
    tags = study_tag_map([c.object for c in cells], a.out) if a.perception else None
    opts = StackOptions(perception=a.perception, store=a.out / "models", runs=a.out / "runs", timeout_s=a.timeout,
                        verbose=a.log_level in ("DEBUG", "INFO"), tags_file=tags, service_config=a.service_config)
    print(f"unopush study {name}: {len(cells)} runs on {min(a.jobs, len(cells))} stack(s)", file=sys.stderr)
    started = time.monotonic()
    rows = run_study(cells, opts, a.jobs)
    meta = {"command": " ".join(["unopush study", name, *argv]), "quick": a.quick, "seeds": seeds,
            "objects": objects, "pose_source": "perception" if a.perception else "truth", "jobs": a.jobs,
            "service_config": None if a.service_config is None else str(a.service_config),
            "wall_s": round(time.monotonic() - started, 1)}
    result = write_outputs(study, rows, meta, a.out)
    for line in study_report.markdown(study, result["table"], rows, meta).splitlines():
        if line.startswith("|"):
            print(line, file=sys.stderr)
    if a.json:
        print(json.dumps(result))
    return 0
