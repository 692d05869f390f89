"""PNG figures of a named study: mean MAE per table line with its min–max spread and the paper's value;
for ``letters`` also the runs' own reference-vs-actual plots (each record's ``path.png``) in one grid."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - after the backend is chosen


def _label(group: dict, columns: tuple[str, ...]) -> str:
    return " ".join(f"{c}={group[c]}" if c in ("N", "Q", "L") else (f"#{group[c]}" if c == "setting" else
                    str(group[c])) for c in columns)


def mae_png(name: str, table: list[dict], columns: tuple[str, ...]) -> bytes:
    """Mean MAE per group (bars), min–max over runs (error bars), the paper's value (dots); runs in the labels."""
    fig, ax = plt.subplots(figsize=(max(5.0, 0.6 * len(table) + 2), 4))
    xs = range(len(table))
    means = [g["mean_mae_mm"] or 0.0 for g in table]
    low = [m - (g["min_mae_mm"] if g["min_mae_mm"] is not None else m) for m, g in zip(means, table, strict=True)]
    high = [(g["max_mae_mm"] if g["max_mae_mm"] is not None else m) - m for m, g in zip(means, table, strict=True)]
    ax.bar(xs, means, yerr=[low, high], capsize=3, color="tab:blue", label="ours (mean, min–max)")
    paper = [(x, g["paper_mae_mm"]) for x, g in zip(xs, table, strict=True) if g.get("paper_mae_mm") is not None]
    if paper:
        ax.plot([p[0] for p in paper], [p[1] for p in paper], "o", color="tab:red", label="paper")
    ax.set_xticks(list(xs), [f"{_label(g, columns)}\n{g['completed']}/{g['runs']}" for g in table],
                  rotation=45 if len(table) > 6 else 0, ha="right" if len(table) > 6 else "center", fontsize=7)
    ax.set_ylabel("MAE (mm)")
    ax.set_title(f"unopush study {name} (completed/runs under each bar)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _png(fig)


def letters_png(rows: list[dict]) -> bytes | None:
    """The letter runs' record plots (reference vs actual) side by side, or None when no record has one."""
    shown = [(r, Path(r["record"]) / "path.png") for r in rows if r.get("record")]
    shown = [(r, p) for r, p in shown if p.is_file()]
    if not shown:
        return None
    cols = min(4, len(shown))
    n_rows = (len(shown) + cols - 1) // cols
    fig, axes = plt.subplots(n_rows, cols, figsize=(3.2 * cols, 3.2 * n_rows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, (row, path) in zip(axes.flat, shown, strict=False):
        ax.imshow(plt.imread(path))
        mae = "–" if row.get("mae_mm") is None else f"{row['mae_mm']:.1f} mm"
        ax.set_title(f"{row['object']} {row['reference'].get('letter')}: {row['status']}, MAE {mae}", fontsize=8)
    fig.tight_layout()
    return _png(fig)


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()
