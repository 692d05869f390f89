"""The run plot on synthetic data: a path panel with the reference's start and direction, the object's
path, the workspace outline and a title naming goal, object and model; an error-over-time panel."""

from __future__ import annotations

import gc

import numpy as np
from unopush.core import trajectories
from unopush.core.workspace import Workspace
from unopush.service import run_plot
from unopush.service.records import RunRecord

REF = trajectories.circle(0.05).points[:, :2]
CENTRE = np.array([0.0, 0.05])  # of the circle that starts at the origin heading +x
ACTUAL = CENTRE + (REF[::4] - CENTRE) * 1.04  # 2 mm outside it all the way
WORKSPACE = Workspace.rectangle((-0.1, 0.1), (-0.05, 0.15))


def synthetic(**changes) -> run_plot.RunPlot:
    fields = {"goal_id": "g1", "status": "succeeded", "reference_xy": REF, "actual_xy": ACTUAL,
              "times_s": np.arange(len(ACTUAL)) * 0.05, "workspace_xy": np.asarray(WORKSPACE.vertices),
              "object_name": "A", "model_name": "cyl-x", "mae_mm": 2.0, "max_error_mm": 2.0} | changes
    return run_plot.RunPlot(**fields)


def labels(ax) -> set[str]:
    return {line.get_label() for line in ax.get_lines()}


def test_the_figure_has_the_path_panel_over_the_error_panel():
    fig = run_plot.draw(synthetic())
    path_ax, error_ax = fig.axes
    assert {"workspace", "reference", "reference start", "object", "object start", "object end"} <= labels(path_ax)
    assert "g1: succeeded" in path_ax.get_title() and "object A, model cyl-x" in path_ax.get_title()
    assert any(child.arrow_patch is not None for child in path_ax.texts)  # the reference's direction
    errors, mean = error_ax.get_lines()
    assert len(errors.get_xdata()) == len(ACTUAL) and error_ax.get_xlabel() == "tracking time [s]"
    np.testing.assert_allclose(errors.get_xdata()[-1], (len(ACTUAL) - 1) * 0.05)
    np.testing.assert_allclose(errors.get_ydata(), 2.0, atol=0.06)  # 2 mm off the circle, less its chords' sagitta
    assert mean.get_label().startswith("mean 2.0")
    assert path_ax.get_position().y0 > error_ax.get_position().y1  # the path above the errors


def test_png_bytes_is_a_png_and_tolerates_a_plot_without_names_or_times():
    png = run_plot.png_bytes(synthetic(times_s=None, object_name="", model_name="", workspace_xy=None, mae_mm=None))
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    fig = run_plot.draw(synthetic(times_s=None, object_name=""))
    assert "object ?, model cyl-x" in fig.axes[0].get_title() and fig.axes[1].get_xlabel() == "tracking step"


def test_png_bytes_leaves_no_figure_behind():
    """A goal's plot is freed when its PNG is made, not at the interpreter's next full collection (which a
    long-lived service runs rarely): with the automatic collector off, no Figure survives three plots."""
    from matplotlib.figure import Figure

    def figures() -> int:
        return sum(isinstance(o, Figure) for o in gc.get_objects())

    gc.collect()  # the other tests' figures
    gc.disable()
    try:
        before = figures()
        for _ in range(3):
            run_plot.png_bytes(synthetic())
        assert figures() == before
    finally:
        gc.enable()


def test_a_record_gives_the_plot_its_times_names_and_workspace(tmp_path):
    record = RunRecord("g2", tmp_path / "g2", reference_xy=REF, workspace=WORKSPACE)
    for k, (x, y) in enumerate(ACTUAL[:3]):
        record.actual_xy.append((x, y))
        record.log("/object_pose", {"object": "B", "x": x, "y": y}, stamp_s=10.0 + k)
        record.log("/feedback", {"state": "tracking", "error_mm": 2.0}, stamp_s=10.0 + 0.5 * k)
    plot = run_plot.RunPlot.of_record(record, {"status": "aborted", "model": "m1", "mae_mm": 2.0})
    assert (plot.object_name, plot.model_name, plot.status) == ("B", "m1", "aborted")
    np.testing.assert_allclose(plot.times_s, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(plot.workspace_xy, WORKSPACE.vertices)
    record.write({"status": "aborted", "model": "m1"})
    assert (tmp_path / "g2" / "path.png").read_bytes()[:4] == b"\x89PNG"
