"""Run-away recovery of the Tracker (docs/algorithm.md, "Run-away recovery") on the SYNTHETIC world."""

from dataclasses import replace

import numpy as np
import pytest
from unopush.bench.study import explore, track
from unopush.core.mpc import MPCConfig
from unopush.core.session import Tracker, TrackerConfig
from unopush.core.synthetic import BOX_B, CYLINDER_X
from unopush.core.trajectories import circle


class _Models:
    dataset = None

    def copy(self):
        return self


def _tracker(cfg: TrackerConfig) -> Tracker:
    from unopush.core.dataset import PushDataset

    return Tracker(_Models(), circle(0.15), cfg=cfg, dataset=PushDataset())


def test_recovery_arms_on_growing_error():
    tr = _tracker(TrackerConfig())
    for e in (0.001, 0.003, 0.004):  # growing but below the bound
        tr.error_m = e
        tr._check_runaway()
    assert tr._relax == 0
    tr.error_m = 0.006  # above 5 mm and grew over the last 2 pushes
    tr._check_runaway()
    assert tr._relax == 1 and tr.recoveries == 1
    tr._relax = 0
    tr.error_m = 0.011  # above the hard bound: armed without a history
    tr._check_runaway()
    assert tr._relax == 1 and tr.recoveries == 2


def test_recovery_disabled():
    tr = _tracker(TrackerConfig(recovery_controls=0))
    for e in (0.004, 0.006, 0.008, 0.02):
        tr.error_m = e
        tr._check_runaway()
    assert tr._relax == 0 and tr.recoveries == 0


def test_update_epsilon_applies_to_tracker_dataset():
    assert _tracker(TrackerConfig(update_epsilon=0.15)).dataset.epsilon == 0.15
    assert _tracker(TrackerConfig(update_epsilon=None)).dataset.epsilon == 0.05


@pytest.mark.parametrize("seed", [1])
def test_transfer_to_box_completes_with_recovery(seed):
    """Models from X transferred to box B with online update (setting #2), seed 1: the paper-like
    loop (no recovery, epsilon 0.05) runs away; with the defaults it completes."""
    models = explore(CYLINDER_X, 10, seed)
    old = replace(TrackerConfig(), recovery_controls=0, update_epsilon=None)
    base = track(models, BOX_B, True, seed, MPCConfig(), tracker_cfg=old)
    assert not base["completed"] and "run-away" in base["failure"], base
    rec = track(models, BOX_B, True, seed, MPCConfig())
    assert rec["completed"], rec
    assert rec["recoveries"] > 0 and rec["mae_mm"] < 8.0, rec
    assert np.isfinite(rec["max_mm"])
