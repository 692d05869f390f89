"""Gamma-chosen first controls (core/forward_candidates.py, MPCConfig.forward_candidates)."""

from dataclasses import replace

import numpy as np
from unopush.core.forward_candidates import control_grid, motion_distance, nearest_forward_controls
from unopush.core.mpc import MPCConfig
from unopush.core.planner import SamplingPlanner
from unopush.core.trajectories import circle

STEP_M = 0.005


class PushAlongTheLine:
    """Gamma: the object moves 5 mm along the push direction -(cos(a + b), sin(a + b)), no turn.
    ``inverse_wrong``: Gamma^-1 answers the push from the other side (the object then goes the
    opposite way), as a model whose two halves disagree does."""

    typical_step_m = STEP_M

    def __init__(self, inverse_wrong: bool):
        self.inverse_wrong = inverse_wrong

    def forward(self, U):
        U = np.asarray(U, dtype=float)
        d = U[:, 0] + U[:, 1]
        return np.stack([-STEP_M * np.cos(d), -STEP_M * np.sin(d), np.zeros(len(U))], 1)

    def inverse(self, G):
        G = np.asarray(G, dtype=float)
        alpha = np.arctan2(-G[:, 1], -G[:, 0]) + (np.pi if self.inverse_wrong else 0.0)
        return np.stack([np.arctan2(np.sin(alpha), np.cos(alpha)), np.zeros(len(G))], 1)


def test_the_grid_covers_every_alpha_step_with_every_beta():
    grid = control_grid(8, (-0.1, 0.1))
    assert grid.shape == (16, 2)
    assert np.allclose(np.sort(np.unique(np.round(np.cos(grid[:, 0]), 9))), np.sort(np.unique(np.round(
        np.cos(2 * np.pi * np.arange(8) / 8), 9))))
    assert set(np.round(grid[:, 1], 9)) == {-0.1, 0.1}
    assert np.all(np.abs(grid[:, 0]) <= np.pi)


def test_motion_distance_counts_a_degree_as_a_millimetre():
    G = np.array([[0.001, 0.0, 0.0], [0.0, 0.0, np.radians(1.0)], [0.003, 0.004, 0.0]])
    assert np.allclose(motion_distance(G, np.zeros(3)), [1.0, 1.0, 5.0])


def test_the_nearest_controls_are_those_gamma_predicts_to_make_the_wish():
    model = PushAlongTheLine(inverse_wrong=False)
    U = nearest_forward_controls(model, np.array([STEP_M, 0.0, 0.0]), 3, control_grid())
    assert U.shape == (3, 2)
    assert np.isclose(np.cos(U[0, 0] + U[0, 1]), -1.0)  # a push from -x: the object moves +x
    G = model.forward(U)
    assert np.all(motion_distance(G, [STEP_M, 0, 0])[:-1] <= motion_distance(G, [STEP_M, 0, 0])[1:])
    assert nearest_forward_controls(model, np.zeros(3), 0, control_grid()).shape == (0, 2)


def _plan(cfg, model, u_prev=None):
    planner = SamplingPlanner(circle(0.15).points, cfg)
    captured = []
    orig = planner.first_controls
    planner.first_controls = lambda *a: captured.append(orig(*a)) or captured[-1]
    # 5 mm outside the circle's first waypoint: the wish points back to it and along it
    result = planner.plan(np.array([0.155, 0.0, 0.0]), 0, model, np.random.default_rng(1), u_prev)
    return result, planner, captured[-1]


def test_with_an_inverse_that_pushes_the_wrong_way_the_planner_takes_a_forward_candidate():
    model = PushAlongTheLine(inverse_wrong=True)
    cfg = replace(MPCConfig(), samples=20, horizon=5, forward_candidates=0)
    plain, _, _ = _plan(cfg, model)
    fixed, planner, U0 = _plan(replace(cfg, forward_candidates=4), model)
    rows = planner.forward_slice(None)
    assert rows == slice(16, 20)
    wish = np.array([-0.005, 0.005, 0.0]) / np.sqrt(2)  # in the body frame: back in and along the circle
    assert np.all(motion_distance(model.forward(U0[rows]), wish) < 2.0)
    assert int(np.argmin(fixed.costs)) in range(16, 20)
    assert fixed.cost < plain.cost - 0.01
    # the chosen control moves the object towards the path under Gamma (the wrong inverse's do not)
    g = model.forward(fixed.control[None])[0]
    assert g[0] < 0 and g[1] > 0


def test_off_the_rollouts_are_unchanged_and_with_u_prev_they_sit_before_the_direction_candidates():
    model = PushAlongTheLine(inverse_wrong=False)
    cfg = replace(MPCConfig(), samples=20, horizon=5)
    assert MPCConfig().forward_candidates == 4  # on by default (docs/algorithm.md, "Forward candidates")
    on, _, U_on = _plan(cfg, model, np.array([0.1, 0.0]))
    off, _, U_off = _plan(replace(cfg, forward_candidates=0), model, np.array([0.1, 0.0]))
    assert np.array_equal(U_on[:16], U_off[:16]) and not np.array_equal(U_on[16:], U_off[16:])
    planner = SamplingPlanner(circle(0.15).points, replace(cfg, forward_candidates=3, direction_candidates=4))
    assert planner.forward_slice(None) == slice(13, 16)       # the direction candidates take 16-19
    assert planner.forward_slice(np.zeros(2)) == slice(17, 20)  # with u_prev there are none
    assert SamplingPlanner(circle(0.15).points, replace(cfg, forward_candidates=50)).forward_slice(None) == \
        slice(2, 20)  # rollouts 0 and 1 stay


def test_when_worse_they_join_only_when_no_rollout_beats_standing_still():
    cfg = replace(MPCConfig(), samples=20, horizon=5, forward_candidates=4, forward_when_worse=True)
    # a right inverse beats standing still: the plan is the plain one
    right = PushAlongTheLine(inverse_wrong=False)
    plain, _, U_plain = _plan(replace(cfg, forward_candidates=0), right)
    kept, planner, U_kept = _plan(cfg, right)
    assert plain.cost < planner.still_cost(np.array([0.155, 0.0, 0.0]), 0)
    assert np.array_equal(kept.costs, plain.costs) and np.array_equal(U_kept, U_plain)
    # a wrong inverse does not: the plan is made again with the candidates, which win
    wrong = PushAlongTheLine(inverse_wrong=True)
    worse, planner, _ = _plan(replace(cfg, forward_candidates=0), wrong)
    assert worse.cost >= planner.still_cost(np.array([0.155, 0.0, 0.0]), 0)
    joined, _, _ = _plan(cfg, wrong)
    assert int(np.argmin(joined.costs)) in range(16, 20) and joined.cost < worse.cost - 0.01
