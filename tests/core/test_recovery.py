"""Run-away recovery of the Tracker (docs/algorithm.md, "Run-away recovery") on the SYNTHETIC world."""

from dataclasses import replace

import numpy as np
import pytest
from unopush.core.mpc import MPCConfig
from unopush.core.session import Tracker, TrackerConfig
from unopush.core.synthetic import BOX_B, CYLINDER_X
from unopush.core.synthetic_runs import explore, track
from unopush.core.trajectories import circle
from unopush.core.workspace import Workspace


class _Models:
    dataset = None

    def copy(self):
        return self


def _tracker(cfg: TrackerConfig) -> Tracker:
    from unopush.core.dataset import PushDataset

    return Tracker(_Models(), circle(0.15), cfg=cfg, dataset=PushDataset())


def test_recovery_arms_on_growing_error():
    tr = _tracker(TrackerConfig(recovery_controls=1))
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


@pytest.mark.parametrize("seed", [1, 3])
def test_transfer_to_box_completes_with_recovery(seed):
    """Models from X transferred to box B with online update (setting #2): with the defaults the
    run completes, using recoveries, and does better than the paper-like loop (no recovery,
    epsilon 0.05), which runs away or ends with a larger MAE. The loop is chaotic: which seeds run
    away depends on rounding (`unopush bench precision --closed-loop`: float64 rollouts seeds 1 and 5
    of 0-5, float32 none), so the test compares rather than expecting a run-away."""
    models = explore(CYLINDER_X, 10, seed)
    old = replace(TrackerConfig(), recovery_controls=0, update_epsilon=None, forget_after=0)
    base = track(models, BOX_B, True, seed, MPCConfig(), tracker_cfg=old)
    rec = track(models, BOX_B, True, seed, MPCConfig())
    assert not base["completed"] or base["mae_mm"] > rec["mae_mm"], (base, rec)
    assert rec["completed"], rec
    assert rec["recoveries"] > 0 and rec["mae_mm"] < 8.0, rec
    assert np.isfinite(rec["max_mm"])


def test_forgetting_drops_only_transferred_samples():
    from unopush.core.dataset import PushDataset

    ds = PushDataset(0.15)
    for a in (0.0, 0.2, 1.0):
        ds.append([a, 0.0], [0.005, 0.0, 0.0])  # transferred
    ds.add([0.45, 0.0], [0.004, 0.0, 0.0])  # own, 0.25 from the transferred 0.2
    assert len(ds) == 4 and ds.own.tolist() == [False, False, False, True]
    # transferred 0.2 (0.2 away) goes, 0.0 (0.4 away) stays; own 0.45 (0.05 < eps) goes
    ds.add([0.4, 0.0], [0.004, 0.0, 0.0], foreign_radius=0.3)
    assert ds.controls[:, 0].tolist() == [0.0, 1.0, 0.4] and ds.own.tolist() == [False, False, True]
    ds.add([0.7, 0.0], [0.004, 0.0, 0.0], foreign_radius=0.35)  # transferred 1.0 goes, own 0.4 stays
    assert ds.controls[:, 0].tolist() == [0.0, 0.4, 0.7]
    assert ds.copy().own.tolist() == [False, True, True]
    tr = _tracker(TrackerConfig())
    assert tr.dataset.own.size == 0


def test_reposition_goes_the_other_way_round_at_the_workspace_edge():
    """The shorter arc to P passes beyond the +x edge (its points would be skipped and the pusher would
    cut through the object): the executor goes round the -x side instead."""
    from unopush.core.execution import ExecutionConfig, PushExecutor

    ex = PushExecutor(ExecutionConfig(workspace=Workspace.rectangle((-0.22, 0.18), (-0.30, 0.30))))
    pose = np.array([0.10, 0.0, 0.0])
    pusher = np.array([0.10, -0.12])  # body angle -90 deg on the virtual circle
    ex.start(np.array([np.pi / 3, 0.0]), pose, pusher)  # P at +60 deg: the short way crosses x = 0.22
    step = ex.tick(pose, pusher)
    assert step.phase == "reposition" and step.path[-1, 0] < pusher[0]
    free = PushExecutor(ExecutionConfig())
    free.start(np.array([np.pi / 3, 0.0]), pose, pusher)
    assert free.tick(pose, pusher).path[-1, 0] > pusher[0]  # unbounded: the shorter way
