"""The MPC's optional cost terms (core/mpc.py MPCConfig, core/planner.py) and Gamma's uncertainty
(core/gp.py ``forward_translation_std``): each changes the cost as documented, and off they change
nothing (the planner with ``switch_cost_horizon_m = 0`` equals the old single-function MPC:
tests/core/test_mpc_fast.py)."""

import math
from dataclasses import replace

import numpy as np
import pytest
from unopush.core.controls import control_distance
from unopush.core.gp import PushModels
from unopush.core.mpc import MPCConfig
from unopush.core.planner import SamplingPlanner, footprint_outside
from unopush.core.synthetic import analytic_push_dataset
from unopush.core.trajectories import circle, resample, square
from unopush.core.workspace import Workspace

POSE = np.array([0.151, 0.002, 0.1])
U_PREV = np.array([3.0, 0.05])


@pytest.fixture(scope="module")
def models():
    return PushModels().fit(analytic_push_dataset(40, np.random.default_rng(3)), rng=np.random.default_rng(3))


def _plan(models, cfg, **kw):
    return SamplingPlanner(circle(0.15).points, cfg).plan(POSE, 0, models, np.random.default_rng(7), U_PREV, **kw)


def test_latent_std_is_predict_std_without_the_noise(models):
    rng = np.random.default_rng(0)
    U = np.stack([rng.uniform(-np.pi, np.pi, 30), rng.uniform(-0.3, 0.3, 30)], 1)
    bank = models.bank("forward")
    full = bank.predict_std(models.control_features(U))[:, :2]
    noise = np.sqrt(bank.noise[:2]) * bank.y_std[:2]
    expect = np.hypot(*np.sqrt(np.maximum(full ** 2 - noise ** 2, 0.0)).T) / 1000.0  # mm -> m
    assert np.allclose(models.forward_translation_std(U), expect, rtol=1e-6, atol=1e-9)
    near = models.forward_translation_std(models.dataset.controls)
    assert np.median(near) < np.median(models.forward_translation_std(U))  # smaller at the data


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_risk_term_adds_weight_times_horizon_times_std(models, precision):
    base = replace(MPCConfig(), kernel_precision=precision)
    plain = _plan(models, base)
    risky = _plan(models, replace(base, risk_weight=0.5))
    first = plain.costs  # same draws: the rollouts are the same, only the cost differs
    U0 = np.asarray(_first_controls(models, base))
    expect = first + 0.5 * base.horizon * models.forward_translation_std(U0)
    assert np.allclose(risky.costs, expect, rtol=1e-5, atol=1e-7)


def _first_controls(models, cfg):
    planner = SamplingPlanner(circle(0.15).points, cfg)
    captured = {}
    orig = planner.first_controls

    def spy(*args):
        captured["U"] = orig(*args)
        return captured["U"]

    planner.first_controls = spy
    planner.plan(POSE, 0, models, np.random.default_rng(7), U_PREV)
    return captured["U"].astype(np.float64)


def test_change_cost_and_unreachable_cost(models):
    base = MPCConfig()
    plain = _plan(models, base)
    U0 = _first_controls(models, base)
    changed = _plan(models, replace(base, change_cost_m=0.01))
    assert np.allclose(changed.costs, plain.costs + 0.01 * control_distance(U0, U_PREV), atol=1e-7)
    mask = np.arange(base.samples) % 2 == 0
    blocked = _plan(models, replace(base, unreachable_cost_m=0.05), reachable=lambda U: mask[:len(U)])
    assert np.allclose(blocked.costs, plain.costs + 0.05 * ~mask, atol=1e-7)
    assert np.array_equal(_plan(models, base, reachable=lambda U: mask).costs, plain.costs)  # off: no effect


def test_data_candidates_are_the_latest_controls(models):
    cfg = replace(MPCConfig(), data_candidates=5)
    U0 = _first_controls(models, cfg)
    assert np.allclose(U0[-5:], models.dataset.controls[-5:], atol=1e-6)
    assert np.allclose(U0[1], U_PREV, atol=1e-6)  # include_previous kept


def _costs_with_and_without_horizon_switch(models, ref_points, pose, progress_index, within_m=0.005):
    u_prev = np.array([np.pi, 0.0])  # pushing from -x: the object moves +x along the reference
    out = []
    for flag in (False, True):
        cfg = replace(MPCConfig(), switch_cost_horizon_m=within_m if flag else 0.0)
        planner = SamplingPlanner(ref_points, cfg)
        out.append(planner.plan(pose, progress_index, models, np.random.default_rng(7), u_prev).costs)
    return out[0], out[1], MPCConfig().switch_cost_m


def test_switch_cost_horizon_charges_the_rollout_that_turns_the_corner_later(models):
    ref = square(0.2).points  # +x from (0, 0), a 90-degree left turn at (0.1, 0)
    corner = int(np.argmin(np.hypot(ref[:, 0] - 0.1, ref[:, 1])))
    off, on, c = _costs_with_and_without_horizon_switch(models, ref, ref[corner - 2].copy(), corner - 2)
    extra = on - off  # same draws: the same rollouts, only the charge differs
    assert np.allclose(extra[(extra > c / 2)], c) and np.allclose(extra[(extra <= c / 2)], 0.0)
    # rollout 1 keeps u_prev (no switch at step 0): it pays only because it must turn within the horizon
    assert extra[1] == pytest.approx(c)


def test_switch_cost_horizon_leaves_a_straight_push_uncharged(models):
    ref = resample([(0.0, 0.0), (0.6, 0.0)])
    off, on, _ = _costs_with_and_without_horizon_switch(models, ref, ref[2].copy(), 2)
    assert on[1] == off[1]  # pushing on along the line needs no switch anywhere in the horizon


def test_switch_cost_horizon_charges_only_the_first_step_far_from_the_reference(models):
    ref = square(0.2).points
    corner = int(np.argmin(np.hypot(ref[:, 0] - 0.1, ref[:, 1])))
    pose = ref[corner - 2] + np.array([0.0, -0.008, 0.0])  # 8 mm off the reference
    off, on, _ = _costs_with_and_without_horizon_switch(models, ref, pose, corner - 2, within_m=0.005)
    assert np.array_equal(on, off)
    _, near, c = _costs_with_and_without_horizon_switch(models, ref, pose, corner - 2, within_m=0.01)
    assert near[1] - off[1] == pytest.approx(c)


def test_footprint_outside_sums_the_farthest_point_beyond_the_edge_over_the_steps():
    ws = Workspace.rectangle((-0.2, 0.2), (-0.3, 0.3))
    traj = np.zeros((3, 3, 2))  # L = 2, Q = 2; rollout 0 stays at the origin
    traj[1:, 0, 1] = [0.15, 0.18]  # rollout 1 moves toward +x, unturned
    traj[1:, 2, 1] = [0.0, math.pi / 2]  # and turns by 90 degrees at step 2
    points = np.array([[0.1, 0.0], [-0.1, 0.0]])  # a 0.2 m long footprint along body x
    cost = footprint_outside(traj, points, ws)
    assert cost[0] == 0.0
    assert cost[1] == pytest.approx(0.05 + 0.0)  # 0.25 - 0.2 at step 1; turned tangent, inside at step 2


def test_reach_cost_adds_weight_times_the_footprint_outside(models):
    base = MPCConfig()
    ws = Workspace.rectangle((-0.2, 0.17), (-0.3, 0.3))  # the circle's +x end lies 0.15 m out
    points = np.array([[0.03, 0.0], [-0.03, 0.0], [0.0, 0.03]])
    plain = _plan(models, base, footprint=(points, ws))  # off: no effect
    assert np.array_equal(plain.costs, _plan(models, base).costs)
    planner = SamplingPlanner(circle(0.15).points, replace(base, reach_cost_weight=2.0))
    charged = planner.plan(POSE, 0, models, np.random.default_rng(7), U_PREV, footprint=(points, ws))
    extra = charged.costs - plain.costs
    assert extra.min() >= 0.0 and extra.max() > 0.0  # the pose is 0.151 + 0.03 m: beyond 0.17 m
    batch = next(iter(planner._batches.values()))
    assert np.allclose(extra, 2.0 * footprint_outside(batch.traj, points, ws), atol=1e-6)


def test_direction_candidates_push_from_every_side_only_without_u_prev(models):
    cfg = replace(MPCConfig(), direction_candidates=8)
    planner = SamplingPlanner(circle(0.15).points, cfg)
    captured = []
    orig = planner.first_controls
    planner.first_controls = lambda *a: captured.append(orig(*a)) or captured[-1]
    for u_prev in (None, U_PREV):
        planner.plan(POSE, 0, models, np.random.default_rng(7), u_prev)
    relaxed, kept = (np.asarray(U, dtype=np.float64) for U in captured)
    alpha = 2 * np.pi * np.arange(8) / 8
    assert np.allclose(np.cos(relaxed[-8:, 0]), np.cos(alpha), atol=1e-6)
    assert np.allclose(np.sin(relaxed[-8:, 0]), np.sin(alpha), atol=1e-6)
    assert np.all(relaxed[-8:, 1] == 0.0)
    plain = _first_controls(models, MPCConfig())
    assert np.allclose(kept, plain)  # with u_prev: no candidates, the draws unchanged
    # a candidate the executor cannot push from is never chosen, the others keep their costs
    refuse = np.zeros(cfg.samples, bool)
    refuse[-8:] = True
    free = planner.plan(POSE, 0, models, np.random.default_rng(7), None)
    blocked = planner.plan(POSE, 0, models, np.random.default_rng(7), None, reachable=lambda U: ~refuse[:len(U)])
    assert np.all(np.isinf(blocked.costs[-8:])) and np.allclose(blocked.costs[:-8], free.costs[:-8])


def test_direction_candidates_can_pay_the_switch(models):
    cfg = replace(MPCConfig(), direction_candidates=8)
    free = SamplingPlanner(circle(0.15).points, cfg).plan(POSE, 0, models, np.random.default_rng(7), None)
    charged = SamplingPlanner(circle(0.15).points, replace(cfg, direction_switch_cost=True)).plan(
        POSE, 0, models, np.random.default_rng(7), None)
    assert np.allclose(charged.costs[-8:], free.costs[-8:] + cfg.switch_cost_m)
    assert np.allclose(charged.costs[:-8], free.costs[:-8])


def test_direction_candidates_wait_for_an_offset(models):
    cfg = replace(MPCConfig(), direction_candidates=8, direction_error_m=0.01, forward_candidates=0)
    ref = circle(0.15).points
    near = ref[3] + np.array([0.0, 0.004, 0.0])  # 4 mm off
    far = ref[3] + np.array([0.0, 0.02, 0.0])    # 20 mm off
    plans = {}
    for name, pose in (("near", near), ("far", far)):
        for c in (cfg, replace(cfg, direction_candidates=0)):
            plans[name, c.direction_candidates] = SamplingPlanner(ref, c).plan(pose, 0, models,
                                                                               np.random.default_rng(7), None)
    assert np.array_equal(plans["near", 8].costs, plans["near", 0].costs)  # near the path: nothing changes
    assert not np.array_equal(plans["far", 8].costs[-8:], plans["far", 0].costs[-8:])
    assert np.array_equal(plans["far", 8].costs[:-8], plans["far", 0].costs[:-8])


def test_directions_when_worse_join_only_when_nothing_beats_standing_still(models):
    ref = circle(0.15).points
    pose = ref[3] + np.array([0.0, 0.02, 0.0])
    with_all = replace(MPCConfig(), direction_candidates=8)
    when_worse = replace(with_all, directions_when_worse=True)

    def plan(cfg, still=None):
        planner = SamplingPlanner(ref, cfg)
        if still is not None:
            planner.still_cost = lambda *a: still
        return planner.plan(pose, 0, models, np.random.default_rng(7), None)

    never = plan(replace(with_all, direction_candidates=0))
    assert np.array_equal(plan(when_worse, still=np.inf).costs, never.costs)  # a plan beats standing still
    assert np.array_equal(plan(when_worse, still=-np.inf).costs, plan(with_all).costs)  # none does: all sides
    # with u_prev the candidates never join, as without the option
    kept = SamplingPlanner(ref, when_worse)
    kept.still_cost = lambda *a: -np.inf
    plain = SamplingPlanner(ref, MPCConfig()).plan(pose, 0, models, np.random.default_rng(7), U_PREV)
    assert np.array_equal(kept.plan(pose, 0, models, np.random.default_rng(7), U_PREV).costs, plain.costs)


def test_standing_still_costs_the_offset_over_the_horizon_and_the_whole_shortfall():
    ref = circle(0.15)
    cfg = MPCConfig()
    planner = SamplingPlanner(ref.points, cfg)
    on_path = ref.points[3]
    nominal = cfg.horizon * cfg.step_m
    assert np.isclose(planner.still_cost(on_path, 3), cfg.progress_weight * nominal)
    off = on_path + np.array([0.0, 0.01, 0.0])
    d = np.hypot(*(ref.points[3:3 + cfg.window, :2] - off[:2]).T).min()
    assert np.isclose(planner.still_cost(off, 3), cfg.horizon * d + cfg.progress_weight * nominal)


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_forward_candidates_on_the_kernel_path_are_the_grid_controls_nearest_the_wish(models, precision,
                                                                                     monkeypatch):
    from unopush.core import planner as planner_module
    from unopush.core.forward_candidates import control_grid, motion_distance

    wishes = []
    orig = planner_module.nearest_forward_controls
    monkeypatch.setattr(planner_module, "nearest_forward_controls",
                        lambda model, wish, n, grid: wishes.append(wish) or orig(model, wish, n, grid))
    cfg = replace(MPCConfig(), kernel_precision=precision, forward_candidates=4)
    U0 = _first_controls(models, cfg)
    plain = _first_controls(models, replace(cfg, forward_candidates=0))
    assert np.array_equal(U0[:-4], plain[:-4])  # the other rollouts keep their draws
    assert len(wishes) == 1 and np.hypot(*wishes[0][:2]) > 1e-4  # rollout 0's desired motion (m)
    grid = control_grid()
    d_grid = np.sort(motion_distance(models.forward(grid), wishes[0]))
    assert np.allclose(motion_distance(models.forward(U0[-4:]), wishes[0]), d_grid[:4], atol=1e-6)
    # Gamma^-1's own answer to that wish (rollout 0) is predicted no nearer than the best grid control,
    # up to the grid's 5-degree spacing
    assert motion_distance(models.forward(plain[:1]), wishes[0])[0] >= d_grid[0] - 1.0
