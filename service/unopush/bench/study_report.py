"""Tables of a named study's rows (pure: no I/O): groups with runs, completed and MAE, and the markdown.

A group is every row with the same key columns (``Study.group_by``) over objects and seeds. Its mean
MAE is over the completed runs only, and ``runs`` / ``completed`` say how many that is, so an aborted
or failed run is always visible next to the mean it is missing from.
"""

from __future__ import annotations

import statistics

from unopush.bench.study_defs import BAUZA_2018, NOT_BUILT, Study, scene_label, shape_of


def completed(row: dict) -> bool:
    return row.get("status") == "succeeded" and row.get("mae_mm") is not None


def _values(row: dict) -> dict:
    """The row's columns and the derived ones: ``shape`` (of the reference) and ``tool`` (of the scene)."""
    return {**row, "shape": shape_of(row["reference"]), "tool": scene_label(row.get("scene"))}


def key_of(row: dict, columns: tuple[str, ...]) -> dict:
    values = _values(row)
    return {c: values[c] for c in columns}


def summarise(study: Study, rows: list[dict]) -> list[dict]:
    """One entry per group in first-seen order: key columns, runs, completed, MAE mean / spread / range, paper."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault(tuple(key_of(row, study.group_by).values()), []).append(row)
    table = []
    for members in groups.values():
        maes = [r["mae_mm"] for r in members if completed(r)]
        key = key_of(members[0], study.group_by)
        table.append({**key, "runs": len(members), "completed": len(maes),
                      "aborted": sum(r.get("status") == "aborted" for r in members),
                      "mean_mae_mm": round(statistics.fmean(maes), 3) if maes else None,
                      "sd_mae_mm": round(statistics.stdev(maes), 3) if len(maes) > 1 else None,
                      "min_mae_mm": round(min(maes), 3) if maes else None,
                      "max_mae_mm": round(max(maes), 3) if maes else None,
                      "paper_mae_mm": study.paper(key), **(study.extra(members) if study.extra else {})})
    return table


def _fmt(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    return "–" if value is None else (f"{value:.2f}" if isinstance(value, float) else str(value))


def markdown(study: Study, table: list[dict], rows: list[dict], meta: dict) -> str:
    """The study's report: what ran, the table (ours beside the paper's), the failed runs."""
    cols = list(study.group_by)
    extra = [k for k in (table[0] if table else {}) if study.extra and k in study.extra([])]
    head = [*cols, "runs", "completed", "mean MAE (mm)", "sd", "min–max", "paper (mm)", *extra]
    lines = [f"# Study `{study.name}`", "", study.summary, "",
             f"Command: `{meta.get('command', '')}`; pose source: {meta.get('pose_source', '')}; "
             f"seeds {meta.get('seeds')}; objects {', '.join(meta.get('objects', []))}"
             + ("; --quick" if meta.get("quick") else "") + ".", "",
             "MAE is averaged over completed runs only; `completed` of `runs` says how many that is.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in table:
        spread = "–" if g["min_mae_mm"] is None else f"{g['min_mae_mm']:.2f}–{g['max_mae_mm']:.2f}"
        cells = [*(_fmt(g[c]) for c in cols), str(g["runs"]), str(g["completed"]), _fmt(g["mean_mae_mm"]),
                 _fmt(g["sd_mae_mm"]), spread, _fmt(g["paper_mae_mm"]), *(_fmt(g[k]) for k in extra)]
        lines.append("| " + " | ".join(cells) + " |")
    if study.run_columns:
        lines += ["", "Every run:", "", "| " + " | ".join(study.run_columns) + " |",
                  "|" + "---|" * len(study.run_columns)]
        lines += ["| " + " | ".join(_fmt(_values(r).get(c)) for c in study.run_columns) + " |" for r in rows]
    if study.name == "baseline":
        lines += ["", "Bauza et al. 2018 in the paper's comparison (mm): "
                  + "; ".join(f"{shape}: " + ", ".join(f"{k} {v}" for k, v in d.items())
                              for shape, d in BAUZA_2018.items()) + "."]
    failed = [r for r in rows if not completed(r)]
    if failed:
        lines += ["", "Runs not completed:", ""]
        lines += [f"- {r['object']} {shape_of(r['reference'])} #{r['setting']} N={r['N']} Q={r['Q']} L={r['L']} "
                  f"seed {r['seed']}: {r.get('status')} ({r.get('reason') or 'no reason'})" for r in failed]
    if NOT_BUILT:
        lines += ["", "Not built: " + "; ".join(f"`{k}` ({v})" for k, v in NOT_BUILT.items()) + "."]
    return "\n".join(lines) + "\n"


def eta_text(done: int, total: int, elapsed_s: float) -> str:
    """``3/12 runs, 40 s elapsed, ETA 120 s`` (no ETA before the first run ends)."""
    eta = "ETA –" if done == 0 else f"ETA {elapsed_s / done * (total - done):.0f} s"
    return f"{done}/{total} runs, {elapsed_s:.0f} s elapsed, {eta}"
