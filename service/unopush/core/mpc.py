"""Sampling MPC over learned push models (paper Alg. 4): its settings and its result.

The MPC itself is ``unopush.core.planner.SamplingPlanner`` (one per reference and configuration; it
keeps its buffers across calls); the greedy Q = 0 control is ``unopush.core.greedy``; the reference
tables are ``unopush.core.mpc_reference``; what the MPC needs from a model is
``unopush.core.rollout_model``.

Costs (``MPCConfig.cost``):

* ``"paper"``: sum_k min_j Delta(Y_j, X_k) (Eq. 5). Kept as the baseline; it does not reward
  progress, so a rollout that stays on the path without moving scores as well as one that advances.
* ``"progress"`` (default, a deviation from the paper): the paper's term plus
  ``progress_weight`` times the arc length NOT covered by the rollout's end relative to the
  nominal advance ``L * step_m``; see docs/algorithm.md for the closed-loop comparison.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class MPCConfig:
    """Sampling MPC settings.

    horizon: L steps; samples: Q rollouts (0 = greedy Gamma^-1); perturb_*: std of the random
    SE(2) perturbation g_xi (m, rad); angle_weight: Delta's m/rad; window: waypoints searched
    ahead of the progress index for the current pose; rollout_window: waypoints searched ahead of a
    rollout's index per step (about one spacing per step);
    cost: "progress" or "paper"; progress_weight: dimensionless weight of the
    progress shortfall (m); step_m: nominal object advance per control (m) for that term;
    include_greedy: rollout 0 is unperturbed (so MPC never does worse than greedy in-model).
    clamp_desired: scale desired motions longer than the model's ``typical_step_m`` down to it
    (direction kept): a GP extrapolating beyond the motions it saw regresses to its mean control.
    switch_cost_m: cost (m) added to rollouts whose first control fails the smoothening test
    ``||u_prev - u|| < sigma`` (it forces a slow reposition around the object); deviation.
    switch_cost_horizon_m: while the object is within this distance (m) of the reference (its nearest
    waypoint in the window), charge ``switch_cost_m`` (once) to every rollout with a control failing
    that test anywhere in the horizon, each step against the one before it, not only at the first
    step: a rollout that pushes on past a corner and turns later then pays the same reposition as one
    that turns now, so the turn is not put off by the cost alone. Farther off (recovering) only the
    first step is charged, which keeps a box pushed on one face instead of switching faces at every
    control. 0 disables.
    include_previous: rollout 1's first control is u_prev (keep pushing the same way).
    lookahead: desired motion aims at Y_{j*+lookahead} (paper: 1; 2 damps the zig-zag).
    max_change: perturbed first controls are limited to this distance (rad) from u_prev (< sigma,
    so they can be smoothened); 0 disables. later_perturb_scale: g_xi scale on steps k >= 1
    (0: each rollout is one first-control candidate scored by its greedy continuation).
    target_heading: feed the reference's heading change into the desired motion (paper) or 0.
    kernel_precision: "float32" (rollout state and GP arrays in float32, used only if the models pass
    ``PushModels.rollout_kernels``' check against float64, else float64) or "float64".
    change_cost_m: cost (m per rad of ``||u_prev - u||``) of a first control's change from u_prev:
    every change is a hop of the pusher around the object (time) and a jitter of the push direction.
    risk_weight: risk-aware cost, ``risk_weight * L * std`` with std Gamma's epistemic translation
    std (m) at the first control (``PushModels.forward_translation_std``, float64; models without it
    add nothing): a first control far from the data is penalised like an offset of its std kept
    over the horizon. 0 disables.
    unreachable_cost_m: cost (m) added to rollouts whose first control the executor cannot push from
    inside the workspace (``plan``'s ``reachable``, ``PushExecutor.reachable``): such a control
    ends in a reposition beside the workspace edge that drags the object. 0 disables.
    reach_cost_weight: cost (m per m) of the contact hull lying outside the workspace along a
    rollout: ``reach_cost_weight * sum_k max_p outside(X_k p)`` over the hull's vertices p (body
    frame, the pusher-centre positions seen in contact, ``PushExecutor.reach_footprint``) carried by
    each predicted pose X_k, ``outside`` the distance beyond the executor's allowed workspace. A box
    whose far end lies beyond the reach cannot be pushed from that side (docs/algorithm.md, "the reach
    edge"); the cost prefers rollouts that turn it tangent there. 0 disables.
    data_candidates: the last rollouts' first controls are replaced by the controls of the models'
    most recent data set samples (up to this many; the rollouts 0 and 1 stay): candidates whose motion
    Gamma knows, for objects whose Gamma^-1 averages unlike pushes (a box moves along a face normal,
    so a diagonal desired motion has no good inverse). 0 disables.
    direction_candidates: when a control is chosen without u_prev (the run-away recovery, the
    first control), this many rollouts (before the data candidates; rollouts 0 and 1 stay) start
    with a push from the directions alpha = 2 pi k / n, beta = 0, at the object's centre from every
    side. Gamma^-1 answers from the data it has: on a box pushed broadside along the path, every
    desired motion maps back to that face, so all rollouts keep an offset of the path alike
    (docs/algorithm.md, "A box that keeps its offset"); these candidates let Gamma judge pushes from
    other faces. A candidate whose push ``plan``'s ``reachable`` refuses is never chosen. 0 disables.
    forward_candidates: this many rollouts (before the direction and data candidates; rollouts 0 and 1
    stay) start with the controls of a fixed grid (alpha every 5 degrees, beta -0.2, 0, 0.2 rad) whose
    Gamma prediction lies nearest the unperturbed rollout's desired first motion
    (``unopush.core.forward_candidates``): candidates that agree with Gamma where Gamma^-1 does not
    (few pushes, boxes; ``core.model_check``). 0 disables. forward_when_worse: they join only when no
    rollout without them is predicted to beat standing still (the plan is then made again with them).
    direction_error_m: the direction candidates join only while the object is farther than this
    (m) from the reference's nearest waypoint (an offset to correct, not the pushes along the path).
    direction_switch_cost: the direction candidates pay ``switch_cost_m`` (each is a reposition to
    another side), so they win only where they save more than a switch.
    directions_when_worse: the direction candidates join only when no rollout without them is
    predicted to beat standing still (``SamplingPlanner.still_cost``): the plan is then made again
    with them.
    See docs/algorithm.md for the measured effect of every deviation.
    """

    horizon: int = 20
    samples: int = 50
    perturb_xy_m: float = 0.001
    perturb_theta_rad: float = 0.02
    angle_weight: float = 0.0
    window: int = 30
    rollout_window: int = 8
    cost: str = "progress"
    progress_weight: float = 0.5
    step_m: float = 0.005
    include_greedy: bool = True
    clamp_desired: bool = True
    switch_cost_m: float = 0.02
    switch_cost_horizon_m: float = 0.005
    include_previous: bool = True
    lookahead: int = 2
    max_change: float = 0.25
    later_perturb_scale: float = 0.0
    target_heading: bool = False
    kernel_precision: str = "float32"
    change_cost_m: float = 0.0
    risk_weight: float = 0.0
    data_candidates: int = 0
    direction_candidates: int = 0
    forward_candidates: int = 4
    forward_when_worse: bool = False
    direction_error_m: float = 0.0
    direction_switch_cost: bool = False
    directions_when_worse: bool = False
    unreachable_cost_m: float = 0.0
    reach_cost_weight: float = 0.0


@dataclass
class MPCResult:
    """control (2,) rad; cost (m, of the chosen rollout); best_rollout (L+1, 3) predicted poses
    (m, m, rad; heading wrapped); target_index: waypoint the first step aims at; costs: (Q,) all
    rollout costs (m). The greedy control (Q = 0) has cost 0, best_rollout the current pose (1, 3)
    and no costs."""

    control: np.ndarray
    cost: float
    best_rollout: np.ndarray
    target_index: int
    costs: np.ndarray = field(default_factory=lambda: np.zeros(0))
