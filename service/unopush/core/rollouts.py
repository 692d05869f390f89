"""Q rollouts of L steps advanced together: the planner's buffers and the phases of one step.

A ``RolloutBatch`` is allocated once per (planner, dtype, model path) and reused by every MPC call;
its methods are the phases of horizon step k (docs/algorithm.md, "MPC"):

* ``search_windows(k)``: nearest waypoint of every rollout's pose X_k in a short window ahead of
  its own (monotonic) waypoint index, and that distance (the cost term of step k);
* ``desired_motion(k)``: the body-frame motion ``g = X_k^-1 Y_{j+lookahead}`` (perturbed by g_xi on
  perturbed steps, clamped to the model's typical step);
* ``inverse_model(k)``: Gamma^-1(g), the controls;
* ``forward_model(a, b)``: Gamma(u), the predicted motions;
* ``integrate(k, g_xy, g_theta)``: ``X_{k+1} = X_k . Gamma(u)``.

The two model paths are the two subclasses: ``KernelRollouts`` evaluates the GP arrays of a
``KernelRolloutModel`` into preallocated buffers (one ``predict_columns`` per model call, done in
place), ``ModelRollouts`` calls a plain ``RolloutModel``'s ``inverse`` / ``forward`` (float64).

Layout: the state is kept as contiguous rows ``traj (L+1, 3, Q)`` (x, y, unwrapped theta);
rotations act on stacked ``(2, Q)`` rows through one ``(2, 2, Q)`` array of cos/sin; windows are
searched on squared distances (square roots taken by the planner at scoring) unless there is an
angle weight. Every floating-point operation and its order is the hot path's, so results are bit
for bit those of the single-function MPC this replaced (tests/core/test_mpc_fast.py).
"""

from __future__ import annotations

import numpy as np

from unopush.core.mpc_reference import WindowTables

# module-level ufuncs: the hot loop calls each about 20 times per step
_add, _subtract, _multiply, _divide, _negative = np.add, np.subtract, np.multiply, np.divide, np.negative
_cos, _sin, _arctan2, _hypot, _exp, _sqrt = np.cos, np.sin, np.arctan2, np.hypot, np.exp, np.sqrt
_maximum, _minimum, _matmul = np.maximum, np.minimum, np.matmul
_min_reduce = np.minimum.reduce


class RolloutBatch:
    """Buffers and model-independent phases of Q rollouts over L steps in ``dtype``.

    Fixed per batch: ``tables`` (the reference's ``WindowTables`` in ``dtype``), the window width
    W, ``n_pert`` perturbed steps, the angle weight ``aw`` (m/rad; 0: position-only distances,
    searched squared) and ``target_heading``. Per call (``start``): the start pose and waypoint,
    the clamp step and the perturbations, drawn by the planner into ``xi_draw``.

    Arrays: traj ``(L+1, 3, Q)``; idx ``(Q,)`` waypoint index of each rollout; dmin ``(L, Q)``
    per-step window minimum (distance, or squared distance if aw == 0); xi_draw ``(n_pert, Q, 3)``
    float64 perturbations as drawn, xi ``(n_pert, 3, Q)`` their rows in ``dtype``; XI ``(7, Q)``
    Gamma^-1 input rows ``[gx, gy, gx^2, gy^2, 1, gt, gt^2]`` (g in m, m, rad); RT ``(2, 2, Q)``
    ``[[c, s], [-s, c]] = R(theta)^T`` per rollout; work rows D ``(2, Q)``, T4 ``(2, 2, Q)``, tmp
    ``(Q,)``, dv ``(2, W, Q)``, d2 ``(W, Q)``.

    Each phase unpacks the buffers it uses from one tuple made here (its views included: a view
    costs about as much as a small ufunc call, an attribute load a tenth of that per name).
    """

    def __init__(self, Q: int, L: int, n_pert: int, tables: WindowTables, aw: float, target_heading: bool,
                 dtype):
        dt = np.dtype(dtype)
        W = tables.win_xy.shape[1]
        self.dtype, self.tables, self.aw, self.target_heading, self.n_pert = dt, tables, aw, target_heading, n_pert
        self.traj = np.empty((L + 1, 3, Q), dtype=dt)
        xys, ts = [x[:2] for x in self.traj], [x[2] for x in self.traj]
        self.idx = idx = np.empty(Q, dtype=np.int64)
        self.dmin = np.empty((L, Q), dtype=dt)
        self.xi_draw = np.empty((n_pert, Q, 3))
        self.xi = np.empty((n_pert, 3, Q), dtype=dt)
        self.XI = XI = np.zeros((7, Q), dtype=dt)
        XI[4] = 1.0
        RT, T4, D, tmp = (np.empty((2, 2, Q), dtype=dt), np.empty((2, 2, Q), dtype=dt), np.empty((2, Q), dtype=dt),
                          np.empty(Q, dtype=dt))
        self.tmp = tmp
        dv, d2 = np.empty((2, W, Q), dtype=dt), np.empty((W, Q), dtype=dt)
        self._search = (xys, ts, idx, tables.win_xy, tables.win_theta, dv, dv[0], dv[1], d2, self.dmin)
        self._desire = (xys, ts, idx, tables.xy_target, tables.theta_target, self.xi, RT, RT[0, 0], RT[0, 1], RT[1, 0],
                        RT[1, 1], D, T4, T4[:, 0], T4[:, 1], XI[:2], XI[0], XI[1], XI[5], XI[5:], tmp)
        self._integrate = (xys, ts, RT.transpose(1, 0, 2), T4, T4[:, 0], T4[:, 1])
        self.step: float | None = None
        self.rotation_zero = False  # XI[5:] (desired rotation and its square) known to be all zero

    def start(self, x: float, y: float, theta: float, j0: int, step: float | None) -> None:
        """Every rollout at the pose ``(x, y, theta)`` (theta on the reference's branch) and waypoint
        ``j0``; ``step`` (m) the clamp of the desired motions, None for no clamp. ``xi_draw`` holds
        this call's perturbations (scaled): they are copied into ``xi``'s rows."""
        self.traj[0, 0], self.traj[0, 1], self.traj[0, 2] = x, y, theta
        self.idx.fill(j0)
        self.xi[...] = self.xi_draw.transpose(0, 2, 1)
        self.step = step
        self.rotation_zero = False

    def search_windows(self, k: int) -> None:
        """Step k >= 1: move each rollout's index to the nearest waypoint of X_k among the W ahead
        and store that minimum in ``dmin[k - 1]``. Indices stay in range (padded tables), so
        ``mode="clip"`` only skips take's buffering."""
        xys, ts, idx, win_xy, win_theta, dv, dv0, dv1, d2, dmin = self._search
        win_xy.take(idx, axis=2, out=dv, mode="clip")  # (2, W, Q)
        dv -= xys[k][:, None, :]
        dv *= dv
        _add(dv0, dv1, out=d2)
        aw = self.aw
        if aw:
            d = _sqrt(d2, out=d2)
            d += aw * np.abs(win_theta.take(idx, axis=1) - ts[k])
        jj = d2.argmin(axis=0)
        _min_reduce(d2, axis=0, out=dmin[k - 1])
        idx += jj

    def desired_motion(self, k: int) -> None:
        """Fill XI's g rows: ``g = X_k^-1 Y_{j+lookahead}``, then ``g . g_xi`` on perturbed steps
        (k < n_pert), the desired rotation (reference heading change with ``target_heading``, else
        0, plus g_xi's) and the clamp: ``f = min(1, step / |g|) == step / max(|g|, step)``."""
        (xys, ts, idx, xy_target, theta_target, xi, RT, RT00, RT01, RT10, RT11, D, T4, T4a, T4b, XI2, gx, gy, gr,
         XI56, tmp) = self._desire
        xy, t = xys[k], ts[k]
        _cos(t, out=RT00)
        _sin(t, out=RT01)
        _negative(RT01, out=RT10)
        RT11[...] = RT00
        xy_target.take(idx, axis=1, out=D, mode="clip")
        D -= xy
        _multiply(RT, D, out=T4)
        _add(T4a, T4b, out=XI2)  # (c dx + s dy, -s dx + c dy)
        if k < self.n_pert:
            gt = _subtract(theta_target.take(idx), t)
            cg, sg = _cos(gt), _sin(gt)
            xk, yk, tk = xi[k]
            gx += _multiply(cg, xk, out=tmp)
            gx -= _multiply(sg, yk, out=tmp)
            gy += _multiply(sg, xk, out=tmp)
            gy += _multiply(cg, yk, out=tmp)
            if self.target_heading:
                _add(gt, tk, out=gr)
            else:
                gr[:] = tk
            self.rotation_zero = False
        elif self.target_heading:
            _subtract(theta_target.take(idx), t, out=gr)
        elif not self.rotation_zero:
            XI56[...] = 0.0
            self.rotation_zero = True
        step = self.step
        if step:
            _hypot(gx, gy, out=tmp)
            _maximum(tmp, step, out=tmp)
            _divide(step, tmp, out=tmp)
            XI2 *= tmp
            if not self.rotation_zero:
                gr *= tmp

    def integrate(self, k: int, g_xy: np.ndarray, g_theta: np.ndarray) -> None:
        """``X_{k+1} = X_k . Gamma(u)``: xy += R(t) g_xy, t += g_theta (g_xy ``(2, Q)``, g_theta ``(Q,)``)."""
        xys, ts, R, T4, T4a, T4b = self._integrate
        _multiply(R, g_xy, out=T4)
        nxy = xys[k + 1]
        _add(T4a, T4b, out=nxy)
        nxy += xys[k]
        _add(ts[k], g_theta, out=ts[k + 1])

    def inverse_model(self, k: int):
        """Gamma^-1 of XI's g rows: ``(a, b)`` controls ``(Q,)`` each; ``a`` may be None when the
        path keeps alpha only as the features ``forward_model`` needs."""
        raise NotImplementedError

    def forward_model(self, a, b):
        """Gamma of the controls (``a`` None: the features are in place already): ``(g_xy (2, Q),
        g_theta (Q,))``."""
        raise NotImplementedError


class KernelRollouts(RolloutBatch):
    """The ``KernelRolloutModel`` path: both GPs evaluated into preallocated buffers.

    ``bind(kernels)`` before each call (a refit makes new kernels: they are re-read and, when N
    changed, the kernel buffers reallocated). XF ``(7, Q)``: Gamma input rows ``[cos a, sin a, beta;
    squares; 1]``; Ki ``(C (N_i+1), Q)`` / Kf ``(C (N_f+1), Q)`` the kernel values; Yi / Yf
    ``(C, 1, Q)`` the model outputs (Gamma^-1: ``(cos a, sin a, beta)`` unnormalised; Gamma: g);
    ua ``(Q,)`` step 0's alpha.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        Q, dt = self.XI.shape[1], self.dtype
        self.XF = np.empty((7, Q), dtype=dt)
        self.XF[6] = 1.0
        self.ua = np.empty(Q, dtype=dt)
        self.kernels = None
        self.Ki = self.Kf = None

    def bind(self, kernels) -> None:
        """Use ``kernels`` (a ``gp.RolloutKernels`` in this batch's dtype). The Gamma^-1 columns are
        permuted to XI's rows ``[gx, gy, gx^2, gy^2, 1, gt, gt^2]``, so with a zero rotation input
        the first 5 rows alone are used (``WTi5``)."""
        if kernels is self.kernels:
            return
        Q, dt, XI, XF = self.XI.shape[1], self.dtype, self.XI, self.XF
        WTi, wi = kernels.inverse
        WTf, wf = kernels.forward
        WTi = np.ascontiguousarray(WTi[:, [0, 1, 3, 4, 6, 2, 5]])
        if self.Ki is None or self.Ki.shape[0] != WTi.shape[0] or self.Kf.shape[0] != WTf.shape[0]:
            self.Ki, self.Kf = np.empty((WTi.shape[0], Q), dtype=dt), np.empty((WTf.shape[0], Q), dtype=dt)
            self.Yi, self.Yf = np.empty((wi.shape[0], 1, Q), dtype=dt), np.empty((wf.shape[0], 1, Q), dtype=dt)
        Ki, Kf, Yi, Yf = self.Ki, self.Kf, self.Yi, self.Yf
        self._inverse = (XI, XI[:2], XI[2:4], XI[:5], XI[5], XI[6], WTi, np.ascontiguousarray(WTi[:, :5]), wi, Ki,
                         Ki.reshape(wi.shape[0], wi.shape[2], Q), Yi, Yi[0, 0], Yi[1, 0], Yi[2, 0], Yi[:2, 0],
                         XF[2], XF[:2], self.ua, self.tmp, kernels.beta_limit)
        self._forward = (XF, XF[0], XF[1], XF[2], XF[:3], XF[3:6], WTf, wf, Kf, Kf.reshape(wf.shape[0], wf.shape[2], Q),
                         Yf, Yf[:2, 0], Yf[2, 0])
        self.kernels = kernels

    def inverse_model(self, k: int):
        """Gamma^-1 into XF's beta row (clipped); at k == 0 alpha = atan2 as ``a`` (the planner then
        constrains the first controls), later only Gamma's features (cos a, sin a) of a = atan2(y1,
        y0), i.e. ``(y0, y1) / |(y0, y1)|``, into XF (``a`` None)."""
        XI, XI2, XI23, XI5, gr, XI6, WTi, WTi5, wi, Ki, Ki3, Yi, Yi0, Yi1, Yi2, Yi01, b, XF01, ua, tmp, lim = (
            self._inverse)
        _multiply(XI2, XI2, out=XI23)
        if self.rotation_zero:  # zero rotation input: its two rows of the exponent matmul drop out
            _exp(_matmul(WTi5, XI5, out=Ki), out=Ki)
        else:
            _multiply(gr, gr, out=XI6)
            _exp(_matmul(WTi, XI, out=Ki), out=Ki)
        _matmul(wi, Ki3, out=Yi)
        _maximum(Yi2, -lim, out=b)
        _minimum(b, lim, out=b)
        if k == 0:
            return _arctan2(Yi1, Yi0, out=ua), b
        _hypot(Yi0, Yi1, out=tmp)
        _maximum(tmp, 1e-300, out=tmp)
        _divide(Yi01, tmp, out=XF01)
        return None, b

    def forward_model(self, a, b):
        XF, XF0, XF1, XF2, XF3, XF36, WTf, wf, Kf, Kf3, Yf, g_xy, g_theta = self._forward
        if a is not None:  # step 0's (constrained) first controls
            XF2[...] = b
            _cos(a, out=XF0)
            _sin(a, out=XF1)
        _multiply(XF3, XF3, out=XF36)
        _exp(_matmul(WTf, XF, out=Kf), out=Kf)
        _matmul(wf, Kf3, out=Yf)
        return g_xy, g_theta


class ModelRollouts(RolloutBatch):
    """The plain ``RolloutModel`` path (float64): ``model.inverse`` / ``model.forward`` on ``(Q, 3)``
    / ``(Q, 2)`` arrays. ``bind(model)`` before each call."""

    def bind(self, model) -> None:
        self.model = model

    def inverse_model(self, k: int):
        U = self.model.inverse(self.XI[[0, 1, 5]].T.copy())
        return U[:, 0], U[:, 1]

    def forward_model(self, a, b):
        g = self.model.forward(np.stack([a, b], 1)).T
        return g[:2], g[2]
