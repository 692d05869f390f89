"""Full loop on the SYNTHETIC push world: Explorer (10 pushes on X) then Tracker on a 0.15 m circle,
with the DEFAULT execution settings (see docs/algorithm.md, "Closed-loop study")."""

import numpy as np
import pytest
from unopush.core.mpc import MPCConfig
from unopush.core.synthetic import CYLINDER_X
from unopush.core.synthetic_runs import explore, track

#: Bound on the circle MAE of the default MPC on X with online update (m); measured 0.55-1.16 mm
#: over seeds 0-2 (`unopush study synthetic --objects X --settings 2`).
MAE_BOUND_M = 0.002
#: Greedy (Q = 0) bound (m); measured about 1 mm.
GREEDY_MAE_BOUND_M = 0.004
#: Tick bound for the circle (0.94 m): measured 915-990 ticks with the default MPC.
TICK_BOUND = 2000
SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def learned():
    return {s: explore(CYLINDER_X, 10, s) for s in SEEDS}


def test_greedy_tracks_circle(learned):
    rec = track(learned[0], CYLINDER_X, True, 0, MPCConfig(samples=0), max_ticks=6000)
    assert rec["mae_mm"] * 1e-3 < GREEDY_MAE_BOUND_M, rec


def test_default_mpc_completes_circle(learned):
    rec = track(learned[0], CYLINDER_X, True, 0, MPCConfig())
    assert rec["completed"], rec
    assert rec["mae_mm"] * 1e-3 < MAE_BOUND_M, rec
    assert rec["ticks"] < TICK_BOUND, rec


def test_every_tick_names_the_executor_phase(learned):
    """Each tracking tick says which executor phase produced its command (kept in the run records); the
    final tick (goal reached) runs none."""
    rec = track(learned[0], CYLINDER_X, True, 0, MPCConfig())
    steps = rec["ticks_by_step"]
    assert set(steps) <= {"reposition", "hop", "approach", "push", "done", ""}, steps
    assert steps["push"] > 0 and steps["approach"] > 0, steps
    assert steps.get("", 0) == 1, steps  # the tick that saw the goal reached
    assert sum(steps.values()) == rec["ticks"], (steps, rec["ticks"])


def test_online_update_beats_no_update_after_transfer(learned):
    """Setting #2 (update) vs #1 (no update) of models learned on X and used on a copy of X run
    with different noise: mean MAE over three seeds at least 20 % lower with the update (measured
    1.11 vs 1.51 mm with the contact-hull executor; 0.9 vs 3 mm before it)."""
    on = [track(learned[s], CYLINDER_X, True, s, MPCConfig())["mae_mm"] for s in SEEDS]
    off = [track(learned[s], CYLINDER_X, False, s, MPCConfig())["mae_mm"] for s in SEEDS]
    assert np.mean(on) < 0.8 * np.mean(off), (on, off)


def test_each_planned_control_leaves_a_plan_note(learned):
    """The ticks that plan a new control carry the MPC's choice (kept in the run records' `/command`):
    one note per control started, its control the one executed, and a keep-u_prev cost exactly when
    the control was planned with u_prev."""
    from unopush.core.session import TickInput, Tracker, TrackerConfig
    from unopush.core.synthetic import SyntheticPushWorld
    from unopush.core.trajectories import anchor_at, circle

    world = SyntheticPushWorld(CYLINDER_X, rng=np.random.default_rng(200))
    tr = Tracker(learned[0].copy(), anchor_at(circle(0.15), world.pose), MPCConfig(), None, True,
                 np.random.default_rng(0), cfg=TrackerConfig())
    pose, pusher, notes = world.pose, world.pusher, []
    for k in range(400):
        out = tr.tick(TickInput(pose, pusher))
        if k == 0:
            assert out.plan is not None
        if out.plan is not None:
            notes.append(out.plan)
            assert np.allclose(out.plan.control, out.control)
            assert (out.plan.keep_cost is None) == out.plan.relaxed
            assert out.plan.cost <= out.plan.median_cost + 1e-12  # the chosen rollout is the cheapest
            json = out.plan.to_json()
            assert len(json["predicted_end"]) == 3 and json["target_index"] >= json["progress_index"] - 30
        pose, pusher = world.step(out.path, out.speed_mps, 0.05)
    assert len(notes) == len(tr.outcomes) + int(tr.exec.busy) and len(notes) > 10
    assert any(not n.relaxed for n in notes)
