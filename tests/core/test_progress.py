"""Progress along the reference (core.progress): monotonic index, re-anchoring at large errors, and
the no-progress count the Tracker aborts on."""

from __future__ import annotations

import numpy as np
from unopush.core.progress import Progress
from unopush.core.trajectories import Reference, resample

LINE = Reference(resample(np.array([[0.0, 0.0], [0.4, 0.0]]), 0.004), 0.004)  # 101 waypoints along +x


def _progress(**over) -> Progress:
    kw = dict(reanchor_error_m=0.02, reanchor_back=30, progress_error_m=0.002)
    kw.update(over)
    return Progress(LINE.points, 30, 0.0, **kw)


def test_the_index_follows_the_object_and_never_goes_back_for_small_errors():
    p = _progress()
    for x in (0.0, 0.02, 0.05, 0.03):  # 0.03: slid back 2 cm, on the path
        p.update([x, 0.001, 0.0])
    assert p.index == 12 and p.reanchors == 0  # stays at x = 0.048 (error below the re-anchor bound)
    assert p.error_m < 0.02


def test_a_knocked_back_object_re_anchors_behind_the_index():
    p = _progress()
    for x in np.arange(0.0, 0.2001, 0.004):
        p.update([x, 0.0, 0.0])
    assert p.index == 50
    p.update([0.12, 0.03, 0.0])  # knocked 8 cm back and 3 cm aside
    assert p.reanchors == 1 and p.index == 30
    assert np.isclose(p.error_m, 0.03, atol=1e-9)


def test_a_lateral_offset_does_not_re_anchor():
    p = _progress()
    for x in np.arange(0.0, 0.2001, 0.004):
        p.update([x, 0.0, 0.0])
    p.update([0.2, 0.05, 0.0])  # 5 cm aside, same arc position
    assert p.reanchors == 0 and p.index == 50 and np.isclose(p.error_m, 0.05)


def test_no_progress_counts_ticks_and_is_reset_by_progress_or_a_falling_error():
    p = _progress()
    p.update([0.1, 0.05, 0.0])
    for _ in range(10):
        p.update([0.1, 0.05 + 1e-4, 0.0])  # stuck 5 cm aside: neither index nor error improve
    assert p.ticks_without_progress == 10
    p.update([0.1, 0.049, 0.0])  # only 1 mm better: not yet progress
    assert p.ticks_without_progress == 11
    p.update([0.1, 0.046, 0.0])  # 3 mm below the lowest since the last progress (0.049)
    assert p.ticks_without_progress == 0
    p.update([0.1, 0.046, 0.0])
    p.update([0.12, 0.046, 0.0])  # moved along the path
    assert p.ticks_without_progress == 0 and p.index == 30
