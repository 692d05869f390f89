"""The run plot ``path.png`` of a goal's record: what happened, at a glance.

Top: the reference (dashed) with its start and direction, the object's path with its start and end,
and the workspace outline where it comes into view; the title names the goal, its status, the
object and the model. Bottom: the object's distance to the reference over the tracking time, with
its mean (the result's MAE). Matplotlib draws off-screen (Agg); nothing here touches the record's
other files.
"""

from __future__ import annotations

import gc
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from unopush.core.trajectories import point_to_polyline

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from unopush.service.records import RunRecord

# how far the direction arrow reaches along the reference (m), at most
ARROW_M = 0.015
# room around the paths in the view: this fraction of their extent, at least VIEW_MARGIN_M
VIEW_MARGIN = 0.25
VIEW_MARGIN_M = 0.02
# the whole workspace is in view when it is at most this many times the paths' extent
WORKSPACE_IN_VIEW = 4.0


@dataclass(frozen=True)
class RunPlot:
    """What the plot shows; positions in metres in the table frame (drawn in mm)."""

    goal_id: str
    status: str = ""
    reference_xy: np.ndarray | None = None    # (M, 2)
    actual_xy: np.ndarray | None = None       # (K, 2): the object while tracking
    times_s: np.ndarray | None = None         # (K,): since tracking began; None: by tracking step
    workspace_xy: np.ndarray | None = None    # (V, 2): the pusher's workspace polygon
    object_name: str = ""
    model_name: str = ""
    mae_mm: float | None = None
    max_error_mm: float | None = None

    @classmethod
    def of_record(cls, record: RunRecord, result: Mapping[str, Any]) -> RunPlot:
        """The plot of a run record and its result: the tracking feedback's stamps give the times
        (when there is one for every tracked pose), the poses the object's name."""
        feedback = [(t_ns, data) for topic, t_ns, data in record.messages
                    if topic == "/feedback" and data.get("state") == "tracking"]
        actual = np.asarray(record.actual_xy, dtype=float).reshape(-1, 2)
        times = None
        if feedback and len(feedback) == len(actual):
            stamps = np.array([t_ns for t_ns, _ in feedback], dtype=float)
            times = (stamps - stamps[0]) * 1e-9
        names = [data.get("object", "") for topic, _, data in record.messages if topic == "/object_pose"]
        return cls(goal_id=record.goal_id, status=str(result.get("status", "")), reference_xy=record.reference_xy,
                   actual_xy=actual, times_s=times,
                   workspace_xy=None if record.workspace is None else np.asarray(record.workspace.vertices),
                   object_name=next((n for n in reversed(names) if n), ""), model_name=result.get("model") or "",
                   mae_mm=result.get("mae_mm"), max_error_mm=result.get("max_error_mm"))

    def errors_mm(self) -> np.ndarray:
        """The object's distance to the reference polyline at every tracked pose (mm)."""
        if self.reference_xy is None or self.actual_xy is None or len(self.actual_xy) == 0:
            return np.zeros(0)
        return point_to_polyline(self.actual_xy, self.reference_xy) * 1e3


def draw(plot: RunPlot) -> Figure:
    """The figure: the paths above, the error over time below."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 8), dpi=100)
    path_ax, error_ax = fig.subplots(2, 1, gridspec_kw={"height_ratios": [3, 1]})
    _draw_paths(path_ax, plot)
    _draw_errors(error_ax, plot)
    path_ax.set_title(title(plot), fontsize=9)
    fig.tight_layout()
    return fig


def png_bytes(plot: RunPlot) -> bytes:
    """The plot as PNG. A Figure (without pyplot: nothing global to close) is a web of reference cycles
    (artists and figure, callback registries, its Agg canvas): only a full collection frees it, which a
    long-lived service runs rarely, so each goal's plot (about 3 MB) stayed in memory and the allocator
    fragmented around it (the service's RSS grew per goal, docs/reliability.md "Soak"). It is collected
    here, once per record, after the goal."""
    out = io.BytesIO()
    figure = draw(plot)
    try:
        figure.savefig(out, format="png")
    finally:
        del figure
        gc.collect()
    return out.getvalue()


def title(plot: RunPlot) -> str:
    lines = [f"{plot.goal_id}: {plot.status}" if plot.status else plot.goal_id]
    lines.append(f"object {plot.object_name or '?'}, model {plot.model_name or '?'}")
    if plot.mae_mm is not None:
        worst = "" if plot.max_error_mm is None else f", max {plot.max_error_mm:.2f} mm"
        lines.append(f"MAE {plot.mae_mm:.2f} mm{worst}")
    return "\n".join(lines)


def _draw_paths(ax: Any, plot: RunPlot) -> None:
    shown: list[np.ndarray] = []
    if plot.workspace_xy is not None and len(plot.workspace_xy) >= 3:
        ring = np.vstack([plot.workspace_xy, plot.workspace_xy[:1]]) * 1e3
        ax.plot(ring[:, 0], ring[:, 1], color="0.6", lw=1, label="workspace")
    ref = plot.reference_xy
    if ref is not None and len(ref):
        mm = np.asarray(ref) * 1e3
        ax.plot(mm[:, 0], mm[:, 1], "k--", lw=1, label="reference")
        ax.plot(*mm[0], "o", color="C2", ms=7, label="reference start")
        _direction_arrow(ax, np.asarray(ref))
        shown.append(mm)
    actual = plot.actual_xy
    if actual is not None and len(actual):
        mm = np.asarray(actual) * 1e3
        ax.plot(mm[:, 0], mm[:, 1], "C0-", lw=1.5, label="object")
        ax.plot(*mm[0], "s", color="C0", ms=5, mfc="none", label="object start")
        ax.plot(*mm[-1], "x", color="C3", ms=7, label="object end")
        shown.append(mm)
    if shown:
        _frame(ax, np.vstack(shown), None if plot.workspace_xy is None else plot.workspace_xy * 1e3)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)  # beside the paths, never over them


def _direction_arrow(ax: Any, ref: np.ndarray) -> None:
    """An arrow from the reference's start along it, ARROW_M long (or to the first point that far)."""
    reach = np.hypot(*(ref - ref[0]).T)
    if reach.max() <= 0.0:
        return
    tip = ref[int(np.argmax(reach >= min(ARROW_M, float(reach.max()))))] * 1e3
    ax.annotate("", xy=tip, xytext=ref[0] * 1e3, arrowprops={"arrowstyle": "-|>", "color": "C2", "lw": 1.5})


def _frame(ax: Any, points_mm: np.ndarray, workspace_mm: np.ndarray | None) -> None:
    """The view: the paths with room around them, the whole workspace too unless it would shrink the
    paths to a speck (more than WORKSPACE_IN_VIEW times their extent; its edge shows where it is near)."""
    lo, hi = points_mm.min(0), points_mm.max(0)
    if workspace_mm is not None:
        ws_extent = float((workspace_mm.max(0) - workspace_mm.min(0)).max())
        if ws_extent <= WORKSPACE_IN_VIEW * float((hi - lo).max()):
            lo, hi = np.minimum(lo, workspace_mm.min(0)), np.maximum(hi, workspace_mm.max(0))
    extent = float((hi - lo).max())
    half = extent / 2 + max(VIEW_MARGIN * extent, VIEW_MARGIN_M * 1e3)  # a square view: equal axes fill it
    centre = (lo + hi) / 2
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)


def _draw_errors(ax: Any, plot: RunPlot) -> None:
    errors = plot.errors_mm()
    times: Sequence[float] | np.ndarray = plot.times_s if plot.times_s is not None else np.arange(len(errors))
    ax.plot(times, errors, "C0-", lw=1, label="distance to the reference")
    if len(errors):
        ax.axhline(float(errors.mean()), color="C1", ls="--", lw=1, label=f"mean {errors.mean():.2f} mm")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    ax.set_xlabel("tracking time [s]" if plot.times_s is not None else "tracking step")
    ax.set_ylabel("error [mm]")
    ax.set_ylim(0.0, max(1.0, 1.15 * float(errors.max())) if len(errors) else 1.0)  # a flat line stays in view
    ax.grid(True, lw=0.3)
