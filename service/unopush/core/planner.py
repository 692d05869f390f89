"""Sampling MPC over learned push models (paper Alg. 4), vectorised over the Q rollouts.

``SamplingPlanner(reference, cfg).plan(pose, progress_index, model, rng, u_prev)`` chooses the first
control of the best of Q sampled rollouts of length L. Per horizon step all Q rollouts are advanced
together (one Gamma^-1 and one Gamma evaluation for the whole batch; ``unopush.core.rollouts``).
Nearest waypoints are searched in a window ahead of each rollout's own (monotonic) index, because
the reference may be closed (a circle). Q = 0 (or L = 0) is the paper's greedy control
(``unopush.core.greedy``). Costs: see ``unopush.core.mpc``.

A planner belongs to one reference and one ``MPCConfig``: its window tables and rollout buffers are
made on the first call per dtype and model path and reused by every later call (the ``Tracker``
keeps one planner per configuration for a whole goal).
"""

from __future__ import annotations

import numpy as np

from unopush.core.controls import control_distance
from unopush.core.execution import SMOOTHING_SIGMA_RAD
from unopush.core.forward_candidates import control_grid, nearest_forward_controls
from unopush.core.greedy import greedy_control
from unopush.core.mpc import MPCConfig, MPCResult
from unopush.core.mpc_reference import PreparedReference
from unopush.core.rollout_model import rollout_kernels_of
from unopush.core.rollouts import KernelRollouts, ModelRollouts, RolloutBatch
from unopush.core.se2 import nearest_waypoint, wrap_angle


def limit_change(U: np.ndarray, u_prev: np.ndarray, rho: float) -> None:
    """Move rows of ``U`` (n, 2) farther than ``rho`` (rad) from ``u_prev`` (2,) (alpha wrapped) onto
    that distance, in place (so their execution can be smoothened)."""
    da = wrap_angle(U[:, 0] - u_prev[0])
    db = U[:, 1] - u_prev[1]
    n = np.hypot(da, db)
    f = np.minimum(1.0, rho / np.maximum(n, 1e-12))
    U[:, 0] = u_prev[0] + da * f
    U[:, 1] = u_prev[1] + db * f


def footprint_outside(traj: np.ndarray, points: np.ndarray, workspace) -> np.ndarray:
    """``(Q,)`` sum over the rollout steps k >= 1 of the largest distance (m) beyond ``workspace`` of
    the body-frame ``points (K, 2)`` carried by the predicted poses ``traj (L+1, 3, Q)``."""
    X = traj[1:].astype(np.float64)
    c, s = np.cos(X[:, 2])[..., None], np.sin(X[:, 2])[..., None]
    bx, by = points[:, 0], points[:, 1]
    table = np.stack([X[:, 0, :, None] + c * bx - s * by, X[:, 1, :, None] + s * bx + c * by], -1)
    return workspace.outside_distance(table).max(axis=-1).sum(axis=0)


class SamplingPlanner:
    """Alg. 4 on one reference with one configuration (see the module docstring).

    ``reference``: ``(M, 3)`` waypoints (m, m, rad) or a ``PreparedReference`` (shared between
    planners of the same reference, e.g. the ``Tracker``'s two look-aheads). One call at a time:
    calls share the buffers (the ``MPCResult`` owns its arrays, so results stay valid).
    """

    def __init__(self, reference, cfg: MPCConfig, smoothing_sigma: float = SMOOTHING_SIGMA_RAD):
        self.smoothing_sigma = float(smoothing_sigma)  # Alg. 5's sigma: the switch cost's test
        self.reference = reference if isinstance(reference, PreparedReference) else PreparedReference(reference)
        self.cfg = cfg
        self.samples, self.horizon = int(cfg.samples), int(cfg.horizon)
        self.window_width, self.lookahead = max(int(cfg.rollout_window), 1), max(int(cfg.lookahead), 0)
        # With later_perturb_scale == 0 only step 0's perturbations are drawn: they are the first
        # Q*3 values of the full (L, Q, 3) draw, so the results are the same; the stream just
        # advances by Q*3 instead of L*Q*3 normals.
        self.perturbed_steps = 1 if cfg.later_perturb_scale == 0.0 else self.horizon
        self._perturb_std = np.array([cfg.perturb_xy_m, cfg.perturb_xy_m, cfg.perturb_theta_rad])
        self._batches: dict[tuple[type, np.dtype], RolloutBatch] = {}
        self._offset_m = np.inf  # this plan's distance (m) to the reference (direction_error_m)
        self._directions_allowed = True  # False: this pass leaves the direction candidates out
        self._forward_grid = control_grid() if cfg.forward_candidates else None
        self._forward_allowed = True  # False: this pass leaves the forward candidates out

    # -- phases --------------------------------------------------------------------------------
    def search_start(self, pose: np.ndarray, progress_index: int) -> int:
        """j*: the waypoint nearest ``pose`` (3,) within ``cfg.window`` from ``progress_index`` (clipped)."""
        M, cfg = len(self.reference), self.cfg
        start = int(min(max(progress_index, 0), M - 1))
        return nearest_waypoint(pose, self.reference.points, start, cfg.window, cfg.angle_weight)

    def draw_perturbations(self, batch: RolloutBatch, rng: np.random.Generator) -> None:
        """g_xi ``(n_pert, Q, 3)`` (m, m, rad) into ``batch.xi_draw``: rollout 0 unperturbed with
        ``include_greedy``, steps >= 1 scaled by ``later_perturb_scale`` (``standard_normal`` ==
        ``normal(0, 1)`` bit for bit)."""
        cfg, xi = self.cfg, batch.xi_draw
        rng.standard_normal(out=xi)
        xi *= self._perturb_std
        if cfg.include_greedy:
            xi[:, 0] = 0.0
        later = cfg.later_perturb_scale
        if later != 1.0 and self.perturbed_steps > 1:
            xi[1:] *= later

    def first_controls(self, a: np.ndarray, b: np.ndarray, u_prev: np.ndarray | None,
                       data: np.ndarray | None = None) -> np.ndarray:
        """Step 0's controls ``(Q, 2)`` from Gamma^-1's ``(a, b)``: perturbed ones limited to
        ``max_change`` from ``u_prev``, rollout 1 set to ``u_prev`` with ``include_previous``, the last
        ``data_candidates`` rollouts set to the last controls of ``data`` (n, 2), if given, and
        without ``u_prev`` the ``direction_candidates`` before them (``direction_slice``)."""
        cfg = self.cfg
        U = np.stack([a, b], 1)
        if u_prev is not None and cfg.max_change > 0:
            limit_change(U[1:] if cfg.include_greedy else U, u_prev, cfg.max_change)
        if cfg.include_previous and u_prev is not None and self.samples > 1:
            U[1] = u_prev
        n_data = self._data_count(data)
        if n_data > 0:
            U[self.samples - n_data:] = data[-n_data:]
        directions = self.direction_slice(u_prev, n_data)
        if directions.stop > directions.start:
            n = directions.stop - directions.start
            U[directions, 0] = wrap_angle(2.0 * np.pi * np.arange(n) / n)
            U[directions, 1] = 0.0
        return U

    def _data_count(self, data: np.ndarray | None) -> int:
        """How many rollouts the ``data_candidates`` take (none without data)."""
        return 0 if data is None else max(min(int(self.cfg.data_candidates), len(data), self.samples - 2), 0)

    def direction_slice(self, u_prev: np.ndarray | None, n_data: int = 0) -> slice:
        """The rollouts whose first control is a ``direction_candidates`` push: none with ``u_prev`` or
        while this plan's pose is within ``direction_error_m`` of the reference."""
        on = u_prev is None and self._offset_m > self.cfg.direction_error_m and self._directions_allowed
        n = max(min(int(self.cfg.direction_candidates), self.samples - 2 - n_data), 0) if on else 0
        end = self.samples - n_data
        return slice(end - n, end)

    def forward_slice(self, u_prev: np.ndarray | None, n_data: int = 0) -> slice:
        """The rollouts whose first control is a ``forward_candidates`` control: just before the
        direction candidates (rollouts 0 and 1 stay)."""
        directions = self.direction_slice(u_prev, n_data)
        n = max(min(int(self.cfg.forward_candidates), directions.start - 2), 0)
        return slice(directions.start - n, directions.start)

    def set_forward_candidates(self, U: np.ndarray, wish: np.ndarray, model, u_prev, n_data: int) -> None:
        """Put the grid controls nearest ``wish`` (3,) under Gamma into ``U``'s ``forward_slice`` rows."""
        rows = self.forward_slice(u_prev, n_data)
        n = rows.stop - rows.start
        if n > 0:
            U[rows] = nearest_forward_controls(model, wish, n, self._forward_grid)

    def score(self, batch: RolloutBatch, j0: int, u0: np.ndarray, u_prev: np.ndarray | None,
              risk: np.ndarray | None = None, later_switch: np.ndarray | None = None) -> np.ndarray:
        """Rollout costs ``(Q,)`` (m, float64): sum_k min_j Delta(Y_j, X_k), k = 1..L, plus the
        progress shortfall (``cost="progress"``), the switch cost of first controls ``u0 (Q, 2)``
        failing the smoothening test against ``u_prev`` (or of rollouts with ``later_switch`` (Q,)
        set: a later control failed it, ``switch_cost_horizon_m``), the change cost and the risk term
        (``risk``: Gamma's translation std (m) at ``u0``, or None). Takes the square roots of
        ``batch.dmin`` in place when the windows were searched squared."""
        cfg, s = self.cfg, self.reference.arc_length
        if not batch.aw:
            np.sqrt(batch.dmin, out=batch.dmin)
        cost = batch.dmin.sum(axis=0, dtype=np.float64)
        if cfg.cost == "progress":
            nominal = min(self.horizon * cfg.step_m, s[-1] - s[j0])
            shortfall = np.maximum(nominal - (s[batch.idx] - s[j0]), 0.0)
            cost += cfg.progress_weight * shortfall
        elif cfg.cost != "paper":
            raise ValueError(f"unknown MPC cost {cfg.cost!r}")
        if u_prev is not None and cfg.switch_cost_m:
            switched = control_distance(u0, u_prev) >= self.smoothing_sigma
            if later_switch is not None:
                switched |= later_switch
            cost += cfg.switch_cost_m * switched
        if u_prev is not None and cfg.change_cost_m:
            cost += cfg.change_cost_m * control_distance(u0, u_prev)
        if risk is not None:
            cost += cfg.risk_weight * self.horizon * risk
        return cost

    # -- one call ------------------------------------------------------------------------------
    def plan(self, pose_xyt, progress_index: int, model, rng: np.random.Generator, u_prev=None,
             reachable=None, footprint=None) -> MPCResult:
        """The control for the object at ``pose_xyt`` (3,) (m, m, rad) with monotonic progress
        index ``progress_index``; ``model`` a ``RolloutModel`` (a ``KernelRolloutModel`` takes the
        kernel path); ``u_prev`` (2,) the previously executed control (for ``max_change``,
        ``include_previous`` and ``switch_cost_m``), None if there is none; ``reachable`` a function
        of the first controls ``(Q, 2)`` returning ``(Q,)`` bool (False: ``unreachable_cost_m``), or
        None; ``footprint`` ``(body-frame points (K, 2), Workspace)`` for ``reach_cost_weight``, or
        None. Draws the perturbations from ``rng``."""
        cfg, ref = self.cfg, self.reference
        pose = np.asarray(pose_xyt, dtype=float)
        if self.samples <= 0 or self.horizon <= 0:
            u, _, target = greedy_control(pose, ref.points, progress_index, model, cfg)
            return MPCResult(u, 0.0, pose[None].copy(), target)
        j0 = self.search_start(pose, progress_index)
        batch = self._batch(model)
        self.draw_perturbations(batch, rng)
        rt = ref.theta
        step = getattr(model, "typical_step_m", None) if cfg.clamp_desired else None
        start = (pose[0], pose[1], rt[j0] + float(wrap_angle(pose[2] - rt[j0])), j0, float(step) if step else None)
        batch.start(*start)
        up = None if u_prev is None else np.asarray(u_prev, dtype=float)
        self._offset_m = float(np.hypot(*(pose[:2] - ref.points[j0, :2])))
        data = getattr(getattr(model, "dataset", None), "controls", None) if cfg.data_candidates else None
        track = bool(up is not None and cfg.switch_cost_m and cfg.switch_cost_horizon_m > 0
                     and self._offset_m <= cfg.switch_cost_horizon_m)
        self._directions_allowed = not cfg.directions_when_worse
        self._forward_allowed = not cfg.forward_when_worse
        u0, cost = self._evaluate(batch, j0, up, data, track, model, reachable, footprint)
        if cfg.forward_when_worse and cfg.forward_candidates and float(cost.min()) >= self.still_cost(pose, j0):
            # no rollout beats standing still: Gamma^-1's answers all go the wrong way under Gamma (few
            # pushes, a box), so try the controls Gamma itself predicts to make the wished motion
            self._forward_allowed = True
            batch.start(*start)
            u0, cost = self._evaluate(batch, j0, up, data, track, model, reachable, footprint)
        if cfg.directions_when_worse and cfg.direction_candidates and up is None and \
                float(cost.min()) >= self.still_cost(pose, j0):
            # no rollout beats standing still: Gamma^-1's answers all push the wrong way (a box whose
            # transferred inverse maps every wish to one face), so try the pushes from every side
            self._directions_allowed = True
            batch.start(*start)
            u0, cost = self._evaluate(batch, j0, up, data, track, model, reachable, footprint)
        q = int(np.argmin(cost))
        best = batch.traj[:, :, q].astype(np.float64)
        best[:, 2] = wrap_angle(best[:, 2])
        return MPCResult(u0[q].astype(np.float64), float(cost[q]), best, min(j0 + 1, len(ref) - 1), cost)

    def still_cost(self, pose: np.ndarray, j0: int) -> float:
        """The cost (m) of a rollout that stays at ``pose``: L times its distance to the nearest
        waypoint of the search window, plus the whole progress shortfall (``cost="progress"``)."""
        cfg, ref = self.cfg, self.reference
        window = ref.points[j0:j0 + max(cfg.window, 1), :2]
        cost = self.horizon * float(np.hypot(*(window - pose[:2]).T).min())
        if cfg.cost == "progress":
            cost += cfg.progress_weight * min(self.horizon * cfg.step_m, ref.arc_length[-1] - ref.arc_length[j0])
        return cost

    def _evaluate(self, batch: RolloutBatch, j0: int, up: np.ndarray | None, data, track: bool, model,
                  reachable, footprint) -> tuple[np.ndarray, np.ndarray]:
        """Roll the batch out from its start and score it: first controls ``(Q, 2)`` and costs ``(Q,)``."""
        cfg = self.cfg
        u0, later_switch = self._roll_out(batch, up, data, track, model)
        cost = self.score(batch, j0, u0, up, self._risk(model, u0), later_switch)
        directions = self.direction_slice(up, self._data_count(data))
        if reachable is not None and (cfg.unreachable_cost_m or directions.stop > directions.start):
            refused = ~np.asarray(reachable(u0.astype(np.float64)), bool)
            if cfg.unreachable_cost_m:
                cost += cfg.unreachable_cost_m * refused
            cost[directions] = np.where(refused[directions], np.inf, cost[directions])
        if cfg.direction_switch_cost:
            # a push from another side is a reposition: it pays the switch like any control failing the
            # smoothening test, so it wins only when it saves more than that (an offset kept over the horizon)
            cost[directions] += cfg.switch_cost_m
        if footprint is not None and cfg.reach_cost_weight:
            cost += cfg.reach_cost_weight * footprint_outside(batch.traj, *footprint)
        return u0, cost

    def _risk(self, model, u0: np.ndarray) -> np.ndarray | None:
        """Gamma's translation std (m) at the first controls, when ``risk_weight`` asks for it and the
        model offers it (``forward_translation_std``)."""
        std = getattr(model, "forward_translation_std", None) if self.cfg.risk_weight else None
        return None if std is None else std(u0.astype(np.float64))

    def _roll_out(self, batch: RolloutBatch, u_prev: np.ndarray | None, data: np.ndarray | None = None,
                  track_switches: bool = False, model=None) -> tuple[np.ndarray, np.ndarray | None]:
        """Advance the batch over the horizon; returns the first controls ``(Q, 2)`` (``data``: see
        ``first_controls``) and, with ``track_switches``, ``(Q,)`` whether a later control of each
        rollout failed the smoothening test against the one before it (else None)."""
        # the phases as bound methods, looked up once (the loop runs them L times)
        search, desire, inverse, forward, integrate = (batch.search_windows, batch.desired_motion,
                                                       batch.inverse_model, batch.forward_model, batch.integrate)
        u0 = prev = None
        later_switch = np.zeros(self.samples, bool) if track_switches else None
        for k in range(self.horizon):
            if k > 0:
                search(k)
            desire(k)
            a, b = inverse(k)
            if k == 0:
                u0 = self.first_controls(a, b, u_prev, data)
                if self._forward_grid is not None and self._forward_allowed and model is not None:
                    # rollout 0's desired motion (unperturbed with include_greedy): Gamma^-1's input rows
                    wish = batch.XI[[0, 1, 5], 0].astype(np.float64)
                    self.set_forward_candidates(u0, wish, model, u_prev, self._data_count(data))
                a, b = u0[:, 0], u0[:, 1]
            if later_switch is not None:
                # the kernel path keeps later alphas only as Gamma's features (cos a, sin a): XF's rows 0, 1
                alpha = np.arctan2(batch.XF[1], batch.XF[0]) if a is None else a
                u = np.stack([alpha, b], 1).astype(np.float64, copy=False)
                if prev is not None:
                    later_switch |= control_distance(u, prev) >= self.smoothing_sigma
                prev = u
            integrate(k, *forward(a, b))
        search(self.horizon)
        return u0, later_switch

    def _batch(self, model) -> RolloutBatch:
        """The one place choosing the model path: the kernel path for a ``KernelRolloutModel`` (its
        kernels' dtype), else the plain ``RolloutModel`` path (float64). Buffers made once per path
        and dtype, bound to this call's model."""
        kernels = rollout_kernels_of(model, self.cfg.kernel_precision)
        kind, dtype = (KernelRollouts, kernels.dtype) if kernels is not None else (ModelRollouts, np.dtype(np.float64))
        batch = self._batches.get((kind, dtype))
        if batch is None:
            cfg = self.cfg
            tables = self.reference.window_tables(self.window_width, self.lookahead, bool(cfg.angle_weight), dtype)
            batch = self._batches[(kind, dtype)] = kind(self.samples, self.horizon, self.perturbed_steps, tables,
                                                        cfg.angle_weight, bool(cfg.target_heading), dtype)
        batch.bind(kernels if kernels is not None else model)
        return batch
