"""Run-away recovery of the Tracker (docs/algorithm.md, "Run-away recovery") on the SYNTHETIC world."""

from dataclasses import replace

import numpy as np
import pytest
from unopush.core.dataset import PushDataset
from unopush.core.execution import PushOutcome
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

    def refit(self, dataset):
        return self


def _tracker(cfg: TrackerConfig) -> Tracker:
    return Tracker(_Models(), circle(0.15), cfg=cfg, dataset=PushDataset())


def test_recovery_arms_on_growing_error():
    tr = _tracker(TrackerConfig(recovery_controls=1))
    for e in (0.001, 0.003, 0.004):  # growing but below the bound
        tr.progress.error_m = e
        tr._check_runaway()
    assert tr._relax == 0
    tr.progress.error_m = 0.006  # above 5 mm and grew over the last 2 pushes
    tr._check_runaway()
    assert tr._relax == 1 and tr.recoveries == 1
    tr._relax = 0
    tr.progress.error_m = 0.011  # above the hard bound: armed without a history
    tr._check_runaway()
    assert tr._relax == 1 and tr.recoveries == 2


def test_recovery_disabled():
    tr = _tracker(TrackerConfig(recovery_controls=0))
    for e in (0.004, 0.006, 0.008, 0.02):
        tr.progress.error_m = e
        tr._check_runaway()
    assert tr._relax == 0 and tr.recoveries == 0


def test_update_epsilon_applies_to_tracker_dataset():
    assert _tracker(TrackerConfig(update_epsilon=0.15)).dataset.epsilon == 0.15
    assert _tracker(TrackerConfig(update_epsilon=None)).dataset.epsilon == 0.05


PAPER_MPC = replace(MPCConfig(), forward_candidates=0)


def test_transfer_to_box_completes_with_recovery():
    """Models from X transferred to box B with online update (setting #2): with the defaults every
    run completes, using recoveries, under 8 mm, and the worst of them beats the worst of the
    paper-like loop (no recovery, epsilon 0.05), which runs away. The loop is chaotic and its digits
    depend on the BLAS kernels, so one seed's comparison is not a claim: on seeds 0-5 the recovery run
    is better on four and worse on two (OpenBLAS Haswell kernels: 3.11 vs 4.69, 1.60 vs 6.28, 2.59 vs
    2.32, 2.55 vs 1.43, 2.08 vs 1.66 and 54.5 vs 5.09 mm, old vs recovery), and which two moves with
    the kernels (docs/algorithm.md, "Corners: the switch charge over the horizon"). What holds on both
    kernels measured is the worst case over seeds 1 and 5: the old loop runs away on 5 (54.5 mm).
    The paper-like loop has no forward candidates either (an MPC deviation: with them it no longer
    runs away, 4.06 mm; the defaults with them give 5.41 and 2.50 mm)."""
    old = replace(TrackerConfig(), recovery_controls=0, update_epsilon=None, forget_after=0)
    base_mae, rec_mae = [], []
    for seed in (1, 5):
        models = explore(CYLINDER_X, 10, seed)
        base = track(models, BOX_B, True, seed, PAPER_MPC, tracker_cfg=old)
        rec = track(models, BOX_B, True, seed, MPCConfig())
        assert rec["completed"], rec
        assert rec["recoveries"] > 0 and rec["mae_mm"] < 8.0, rec
        assert np.isfinite(rec["max_mm"])
        base_mae.append(base["mae_mm"] if base["completed"] else np.inf)
        rec_mae.append(rec["mae_mm"])
    assert max(rec_mae) < max(base_mae), (base_mae, rec_mae)


def test_forgetting_drops_only_transferred_samples():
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


def _run_knocked(seed: int, knock_xy=(0.0, 0.05), cfg: TrackerConfig | None = None):
    """X's models track a 0.2 m line on X; at 40 % of it the object is knocked by ``knock_xy`` (m)."""
    from unopush.core.session import TickInput
    from unopush.core.synthetic import SyntheticPushWorld
    from unopush.core.synthetic_runs import TICK_S
    from unopush.core.trajectories import anchor_at, letter

    models = explore(CYLINDER_X, 10, seed)
    world = SyntheticPushWorld(CYLINDER_X, rng=np.random.default_rng(seed + 200))
    tr = Tracker(models.copy(), anchor_at(letter("I", 0.2), world.pose), MPCConfig(), None, True,
                 np.random.default_rng(seed), cfg=cfg)
    pose, pusher, knocked, errors = world.pose, world.pusher, None, []
    while True:
        out = tr.tick(TickInput(pose, pusher))
        errors.append(out.error_m)
        if out.phase in ("done", "failed"):
            return tr, out, knocked, np.array(errors)
        if knocked is None and out.progress > 0.4:
            world.pose = world.pose + np.array([*knock_xy, 0.0])
            knocked = tr.ticks
        pose, pusher = world.step(out.path, out.speed_mps, TICK_S)


@pytest.mark.parametrize("seed", [0, 1])
def test_an_object_knocked_off_the_path_is_brought_back(seed):
    """Knocked 50 mm aside mid-run: the tracker steers it back and completes (the old loop aborted
    at 30 mm); the push that saw the knock is not learned from."""
    tr, out, knocked, errors = _run_knocked(seed)
    assert out.phase == "done", out.failure
    assert errors[knocked:].max() > 0.045
    back = knocked + int(np.argmax(errors[knocked:] < 0.003))
    assert errors[back] < 0.003 and back < len(errors) - 20  # back on the path well before the end
    assert tr.disturbances >= 1


def test_an_object_knocked_back_along_the_path_re_anchors():
    tr, out, knocked, errors = _run_knocked(0, knock_xy=(-0.06, 0.02))
    assert out.phase == "done", out.failure
    assert tr.progress.reanchors >= 1


def test_the_object_leaving_the_workspace_aborts_with_that_reason():
    from unopush.core.execution import ExecutionConfig
    from unopush.core.session import TickInput

    ws = Workspace.rectangle((-0.22, 0.18), (-0.30, 0.30))
    tr = Tracker(_Models(), circle(0.15), exec_cfg=ExecutionConfig(workspace=ws), cfg=TrackerConfig(),
                 dataset=PushDataset())
    out = tr.tick(TickInput(np.array([0.19, 0.0, 0.0]), np.array([0.0, 0.0])))
    assert out.phase == "failed" and out.failure.startswith("object left the workspace: its centre (0.190, 0.000)")


def test_no_progress_aborts_after_its_loop_time():
    from unopush.core.session import TickInput

    tr = _tracker(TrackerConfig(no_progress_s=1.0))
    tr.exec.start = lambda *a, **k: False  # never moves: no MPC, no execution needed for this rule
    tr._start_control = lambda pose, pusher: type("S", (), {"path": pusher[None], "speed_mps": 0.0, "phase": ""})()
    pose = np.array([0.0, 0.05, 0.0])  # 5 cm off the circle's start, never moving
    outs = [tr.tick(TickInput(pose, np.zeros(2))) for _ in range(22)]
    assert [o.phase for o in outs].index("failed") == 21  # 20 ticks x 0.05 s = 1 s without progress, then > 1 s
    assert outs[-1].failure.startswith("no progress for 1 s of loop time: progress index 0/")


def _outcome(motion, touched=True) -> PushOutcome:
    zero = np.zeros(3)
    return PushOutcome(np.array([0.5, 0.0]), zero, np.asarray(motion, float), np.asarray(motion, float), touched)


def test_empty_pushes_end_in_a_re_approach_from_the_virtual_circle():
    tr = _tracker(TrackerConfig(max_empty_pushes=3))
    tr.exec.contact_radius_max = 0.05
    tr._on_outcome(_outcome([0.004, 0.0, 0.0]))  # a real push
    assert tr.pushes_done == 1 and tr.last_u is not None
    tr._on_outcome(_outcome([0.0, 0.0, 0.0], touched=False))  # a miss
    tr._on_outcome(_outcome([0.0004, 0.0002, 0.004]))  # "touched" (noise onset) but hardly moved: empty
    assert tr.empty_pushes == 2 and tr.reapproaches == 0 and tr.last_u is None and len(tr.dataset) == 1
    tr._on_outcome(_outcome([0.0002, 0.0, -0.002]))
    assert tr.reapproaches == 1 and tr.empty_pushes == 0
    assert tr.exec.contact_radius_max == 0.0 and tr.exec.clear_radius() == tr.exec.cfg.virtual_radius_m
    assert tr.pushes_done == 1  # empty pushes are neither pushes nor data


def test_a_disturbed_push_is_not_learned_from():
    tr = _tracker(TrackerConfig())
    tr._on_outcome(_outcome([0.004, 0.05, 0.1]))  # 50 mm in one 5 mm push: knocked
    assert tr.disturbances == 1 and len(tr.dataset) == 0 and tr.pushes_done == 1
