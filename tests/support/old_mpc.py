"""The ORACLE of the planner tests: ``mpc_control`` as it was before the planner object (commit
e4c4645, ``unopush/core/mpc.py``), with the private helpers it used, kept verbatim. The planner
must reproduce every output of it bit for bit (tests/core/test_mpc_fast.py). Do not edit: the one
change is `OLD_SIGMA`, the value of the since removed `MPCConfig.sigma` (now `ExecutionConfig.sigma`)."""

from __future__ import annotations

import numpy as np
from unopush.core.controls import control_distance
from unopush.core.mpc import MPCConfig, MPCResult
from unopush.core.rollout_model import RolloutModel
from unopush.core.se2 import nearest_waypoint, relative_xyt, wrap_angle

OLD_SIGMA = 0.3  # MPCConfig.sigma of the old code (now ExecutionConfig.sigma, given to the planner)


def _cumlen(reference: np.ndarray) -> np.ndarray:
    seg = np.hypot(*np.diff(reference[:, :2], axis=0).T)
    return np.concatenate([[0.0], np.cumsum(seg)])


def clamp_motions(G: np.ndarray, model, cfg: MPCConfig) -> np.ndarray:
    """Scale rows of ``G`` (n, 3) whose translation exceeds ``model.typical_step_m`` (in place)."""
    step = getattr(model, "typical_step_m", None) if cfg.clamp_desired else None
    if step:
        n = np.hypot(G[:, 0], G[:, 1])
        f = np.minimum(1.0, step / np.maximum(n, 1e-12))
        G *= f[:, None]
    return G


def greedy_control(pose_xyt, reference, progress_index: int, model: RolloutModel, cfg: MPCConfig):
    """Q = 0: ``Gamma^-1(X^-1 Y_{j*+1})`` (clamped, see ``clamp_motions``) with j* the nearest
    waypoint in the window. Returns (u, j*, j*+1)."""
    ref = np.asarray(reference, dtype=float)
    j = nearest_waypoint(pose_xyt, ref, progress_index, cfg.window, cfg.angle_weight)
    target = min(j + 1, len(ref) - 1)
    g = relative_xyt(np.asarray(pose_xyt, dtype=float), ref[target])
    return model.inverse(clamp_motions(g[None], model, cfg))[0], j, target


def prepare_reference(reference) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Split a ``(M, 3)`` reference into x, y, unwrapped heading and cumulative arc length (m).

    Unwrapped headings let the hot loop take heading differences without wrapping: the rollout
    heading is started on the branch nearest the reference and evolves continuously.
    """
    ref = np.asarray(reference, dtype=float)
    return (np.ascontiguousarray(ref[:, 0]), np.ascontiguousarray(ref[:, 1]), np.unwrap(ref[:, 2]),
            _cumlen(ref))


def _limit_change(U: np.ndarray, u_prev: np.ndarray, rho: float) -> None:
    """Move rows of ``U`` (n, 2) farther than ``rho`` from ``u_prev`` (alpha wrapped) onto that
    distance, in place (so their execution can be smoothened)."""
    da = wrap_angle(U[:, 0] - u_prev[0])
    db = U[:, 1] - u_prev[1]
    n = np.hypot(da, db)
    f = np.minimum(1.0, rho / np.maximum(n, 1e-12))
    U[:, 0] = u_prev[0] + da * f
    U[:, 1] = u_prev[1] + db * f


_WINDOW_CACHE: dict = {}


def _windows(prepared, width: int, lookahead: int, angles: bool, dtype=np.float64):
    """Padded reference arrays and window tables of a ``prepare_reference`` tuple (cached per
    tuple identity; the tuple is kept alive by the cache entry).

    The reference is padded with ``width + lookahead`` copies of its last waypoint so that
    windows and look-ahead targets never need clipping (a clipped index repeats the last
    waypoint; argmin keeps the first of equal values, so the results are the same).
    Returns ``(xy_target (2, M) view: padded xy shifted by lookahead, win_xy (2, width, M),
    win_t (width, M) or None)`` with ``win[..., w, j] = padded[..., j + w]``.
    """
    key = (id(prepared), width, lookahead, angles, np.dtype(dtype).char)
    hit = _WINDOW_CACHE.get(key)
    if hit is not None and hit[0] is prepared:
        return hit[1]
    rx, ry, rt = prepared[0], prepared[1], prepared[2]
    M, pad = len(rx), width + lookahead
    P = np.empty((3, M + pad), dtype=dtype)
    for i, v in enumerate((rx, ry, rt)):
        P[i, :M] = v
        P[i, M:] = v[-1]
    win = np.empty((3, width, M), dtype=dtype)
    for w in range(width):
        win[:, w] = P[:, w:w + M]
    out = (P[:2, lookahead:lookahead + M], np.ascontiguousarray(win[:2]), win[2] if angles else None,
           P[2, lookahead:lookahead + M])
    if len(_WINDOW_CACHE) >= 8:
        _WINDOW_CACHE.clear()
    _WINDOW_CACHE[key] = (prepared, out)
    return out


_KERNEL_CACHE: dict = {}


def _inverse_rows(kern):
    """``(WTi, WTi[:, :5], wi)``: the inverse kernel columns permuted to the rows ``[gx, gy, gx^2,
    gy^2, 1, gt, gt^2]`` (contiguous; cached per ``RolloutKernels`` identity, kept alive by the
    cache entry; a refit builds a new ``RolloutKernels``)."""
    hit = _KERNEL_CACHE.get(id(kern))
    if hit is not None and hit[0] is kern:
        return hit[1]
    WTi, wi = kern.inverse
    WTi = np.ascontiguousarray(WTi[:, [0, 1, 3, 4, 6, 2, 5]])
    out = (WTi, np.ascontiguousarray(WTi[:, :5]), wi)
    if len(_KERNEL_CACHE) >= 8:
        _KERNEL_CACHE.clear()
    _KERNEL_CACHE[id(kern)] = (kern, out)
    return out


def mpc_control(pose_xyt, reference, progress_index: int, model: RolloutModel, cfg: MPCConfig,
                rng: np.random.Generator, prepared=None, u_prev=None) -> MPCResult:
    """Alg. 4: choose the first control of the best of Q sampled rollouts of length L.

    ``reference`` is ``(M, 3)`` waypoints (m, m, rad); ``progress_index`` the monotonic index of
    the object's progress; ``prepared`` optional ``prepare_reference(reference)`` to skip that work
    (and to reuse cached window tables across calls); ``u_prev`` the previously executed control
    (for ``switch_cost_m``), None if there is none.

    Hot path (docs/algorithm.md): the rollout state is kept as contiguous rows ``(3, Q)`` in one
    preallocated ``(L+1, 3, Q)`` array; rotations act on stacked ``(2, Q)`` rows through one
    ``(2, 2, Q)`` array of cos/sin; the reference is padded so windows and look-ahead targets
    need no clipping; windows are searched on squared distances (the minima's square roots are
    summed at the end); with a model offering ``rollout_kernels()`` (``PushModels``) every model
    call is one ``gp.predict_columns`` into preallocated buffers, otherwise ``inverse``/``forward``.
    """
    ref = np.asarray(reference, dtype=float)
    pose = np.asarray(pose_xyt, dtype=float)
    M, Q, L = len(ref), int(cfg.samples), int(cfg.horizon)
    if Q <= 0 or L <= 0:
        u, j, target = greedy_control(pose, ref, progress_index, model, cfg)
        return MPCResult(u, 0.0, pose[None].copy(), target)
    if prepared is None:
        prepared = prepare_reference(ref)
    rt, s = prepared[2], prepared[3]
    start = int(min(max(progress_index, 0), M - 1))
    j0 = nearest_waypoint(pose, ref, start, cfg.window, cfg.angle_weight)
    aw = cfg.angle_weight
    W, la = max(int(cfg.rollout_window), 1), max(int(cfg.lookahead), 0)
    kern = model.rollout_kernels(cfg.kernel_precision) if hasattr(model, "rollout_kernels") else None
    dt = kern.dtype if kern is not None else np.float64  # the rollout state is kept in the kernels' dtype
    xy_target, wxy, wt, t_target = _windows(prepared, W, la, bool(aw), dt)
    # perturbations (n_pert, Q, 3), rollout 0 unperturbed if include_greedy (standard_normal ==
    # normal(0, 1) bit for bit). With later_perturb_scale == 0 only step 0's are drawn: they are
    # the first Q*3 values of the full (L, Q, 3) draw, so the results are the same; the stream
    # just advances by Q*3 instead of L*Q*3 normals.
    later = cfg.later_perturb_scale
    n_pert = 1 if later == 0.0 else L  # steps with a perturbation
    xi = rng.standard_normal(size=(n_pert, Q, 3))
    xi *= np.array([cfg.perturb_xy_m, cfg.perturb_xy_m, cfg.perturb_theta_rad])
    if cfg.include_greedy:
        xi[:, 0] = 0.0
    if later != 1.0 and n_pert > 1:
        xi[1:] *= later
    xi = np.ascontiguousarray(xi[:n_pert].transpose(0, 2, 1), dtype=dt)  # (n_pert, 3, Q) rows
    theta0 = rt[j0] + float(wrap_angle(pose[2] - rt[j0]))  # heading on the reference's branch
    traj = np.empty((L + 1, 3, Q), dtype=dt)
    traj[0, 0], traj[0, 1], traj[0, 2] = pose[0], pose[1], theta0
    idx = np.full(Q, j0)
    dmin = np.empty((L, Q), dtype=dt)  # per step: min over the window of Delta (or Delta^2 if aw == 0)
    last = M - 1
    step = getattr(model, "typical_step_m", None) if cfg.clamp_desired else None
    step = float(step) if step else None
    keep_prev = bool(cfg.include_previous and u_prev is not None and Q > 1)
    clip = bool(u_prev is not None and cfg.max_change > 0)
    up = None if u_prev is None else np.asarray(u_prev, dtype=float)
    # Gamma^-1 input rows [gx, gy, gx^2, gy^2, 1, gt, gt^2] (g in m, m, rad): the kernel columns
    # are permuted to match, so with a zero rotation input the first 5 rows alone are used.
    XI = np.zeros((7, Q), dtype=dt)
    XF = np.empty((7, Q), dtype=dt)  # Gamma input rows [cos a, sin a, beta; squares; 1]
    XI[4] = 1.0
    XF[6] = 1.0
    RT = np.empty((2, 2, Q), dtype=dt)  # [[c, s], [-s, c]] = R(t)^T per rollout; R = RT.transpose(1, 0, 2)
    R = RT.transpose(1, 0, 2)
    T4 = np.empty((2, 2, Q), dtype=dt)
    tmp, ua = np.empty(Q, dtype=dt), np.empty(Q, dtype=dt)
    if kern is not None:
        WTi, WTi5, wi = _inverse_rows(kern)
        WTf, wf = kern.forward
        Ki, Kf = np.empty((WTi.shape[0], Q), dtype=dt), np.empty((WTf.shape[0], Q), dtype=dt)
        Ki3, Kf3 = Ki.reshape(wi.shape[0], wi.shape[2], Q), Kf.reshape(wf.shape[0], wf.shape[2], Q)
        Yi, Yf = np.empty((wi.shape[0], 1, Q), dtype=dt), np.empty((wf.shape[0], 1, Q), dtype=dt)
        lim = kern.beta_limit
    u0 = None
    arctan2, cos, sin, multiply, add, subtract, matmul, exp = (
        np.arctan2, np.cos, np.sin, np.multiply, np.add, np.subtract, np.matmul, np.exp)
    maximum, minimum, sqrt, divide, hypot, negative = (
        np.maximum, np.minimum, np.sqrt, np.divide, np.hypot, np.negative)
    gr_zero = False  # XI[2] (desired rotation) known to be all zero
    minreduce = np.minimum.reduce
    target_heading = bool(cfg.target_heading)
    # views of the fixed buffers, made once (a view costs about as much as a small ufunc call)
    gx, gy, gr, XI2, XI23, XI5, XI56, XI6 = XI[0], XI[1], XI[5], XI[:2], XI[2:4], XI[:5], XI[5:], XI[6]
    T4a, T4b, RT00, RT01, RT10, RT11 = T4[:, 0], T4[:, 1], RT[0, 0], RT[0, 1], RT[1, 0], RT[1, 1]
    XF2, XF3, XF36, XF01, XF0, XF1 = XF[2], XF[:3], XF[3:6], XF[:2], XF[0], XF[1]
    if kern is not None:
        Yi0, Yi1, Yi2, Yi01 = Yi[0, 0], Yi[1, 0], Yi[2, 0], Yi[:2, 0]
        g = Yf[:, 0]
        g01, g2 = g[:2], g[2]
    dv = np.empty((2, W, Q), dtype=dt)
    dv0, dv1, d2 = dv[0], dv[1], np.empty((W, Q), dtype=dt)
    D = np.empty((2, Q), dtype=dt)
    xy, t = traj[0, :2], traj[0, 2]
    for k in range(L + 1):
        if k > 0:
            # nearest waypoint in a short window ahead of each rollout's own index (monotonic);
            # indices stay in range (padded tables), so mode="clip" only skips take's buffering
            wxy.take(idx, axis=2, out=dv, mode="clip")  # (2, W, Q)
            dv -= xy[:, None, :]
            dv *= dv
            add(dv0, dv1, out=d2)
            if aw:
                d = sqrt(d2, out=d2)
                d += aw * np.abs(wt.take(idx, axis=1) - t)
            jj = d2.argmin(axis=0)
            minreduce(d2, axis=0, out=dmin[k - 1])
            idx += jj
            if k == L:
                break
        # desired body-frame motion g = X^-1 Y_{j*+lookahead} (then g . g_xi on perturbed steps)
        cos(t, out=RT00)
        sin(t, out=RT01)
        negative(RT01, out=RT10)
        RT11[...] = RT00
        xy_target.take(idx, axis=1, out=D, mode="clip")
        D -= xy
        multiply(RT, D, out=T4)
        add(T4a, T4b, out=XI2)  # (c dx + s dy, -s dx + c dy)
        if k < n_pert:
            gt = subtract(t_target.take(idx), t)
            cg, sg = cos(gt), sin(gt)
            xk, yk, tk = xi[k]
            gx += multiply(cg, xk, out=tmp)
            gx -= multiply(sg, yk, out=tmp)
            gy += multiply(sg, xk, out=tmp)
            gy += multiply(cg, yk, out=tmp)
            if target_heading:
                add(gt, tk, out=gr)
            else:
                gr[:] = tk
            gr_zero = False
        elif target_heading:
            subtract(t_target.take(idx), t, out=gr)
        elif not gr_zero:
            XI56[...] = 0.0
            gr_zero = True
        if step:  # clamp_motions in place: f = min(1, step / |g|) == step / max(|g|, step)
            hypot(gx, gy, out=tmp)
            maximum(tmp, step, out=tmp)
            divide(step, tmp, out=tmp)
            XI2 *= tmp
            if not gr_zero:
                gr *= tmp
        if kern is not None:
            multiply(XI2, XI2, out=XI23)
            if gr_zero:  # zero rotation input: its two rows of the exponent matmul drop out
                exp(matmul(WTi5, XI5, out=Ki), out=Ki)
            else:
                multiply(gr, gr, out=XI6)
                exp(matmul(WTi, XI, out=Ki), out=Ki)
            matmul(wi, Ki3, out=Yi)
            b = XF2
            maximum(Yi2, -lim, out=b)
            minimum(b, lim, out=b)
            if k == 0:
                a = arctan2(Yi1, Yi0, out=ua)
            else:  # Gamma features (cos a, sin a) of a = atan2(y1, y0): (y0, y1) / |(y0, y1)|
                hypot(Yi0, Yi1, out=tmp)
                maximum(tmp, 1e-300, out=tmp)
                divide(Yi01, tmp, out=XF01)
                a = None
        else:
            U = model.inverse(XI[[0, 1, 5]].T.copy())
            a, b = U[:, 0], U[:, 1]
        if k == 0:
            U = np.stack([a, b], 1)
            if clip:
                _limit_change(U[1:] if cfg.include_greedy else U, up, cfg.max_change)
            if keep_prev:
                U[1] = up
            u0 = U
            a, b = U[:, 0], U[:, 1]
            XF2[...] = b
        if kern is not None:
            if a is not None:
                cos(a, out=XF0)
                sin(a, out=XF1)
            multiply(XF3, XF3, out=XF36)
            exp(matmul(WTf, XF, out=Kf), out=Kf)
            matmul(wf, Kf3, out=Yf)
        else:
            g = model.forward(np.stack([a, b], 1)).T
            g01, g2 = g[:2], g[2]
        # X_{k+1} = X_k . Gamma(u): xy += R(t) g_xy, t += g_t
        nxt = traj[k + 1]
        nxy, nt = nxt[:2], nxt[2]
        multiply(R, g01, out=T4)
        add(T4a, T4b, out=nxy)
        nxy += xy
        add(t, g2, out=nt)
        xy, t = nxy, nt
    if not aw:
        np.sqrt(dmin, out=dmin)
    cost = dmin.sum(axis=0, dtype=np.float64)  # sum_k min_j Delta(Y_j, X_k), k = 1..L
    if cfg.cost == "progress":
        nominal = min(L * cfg.step_m, s[-1] - s[j0])
        shortfall = np.maximum(nominal - (s[idx] - s[j0]), 0.0)
        cost += cfg.progress_weight * shortfall
    elif cfg.cost != "paper":
        raise ValueError(f"unknown MPC cost {cfg.cost!r}")
    if u_prev is not None and cfg.switch_cost_m:
        cost += cfg.switch_cost_m * (control_distance(u0, up) >= OLD_SIGMA)
    q = int(np.argmin(cost))
    best = traj[:, :, q].astype(np.float64)
    best[:, 2] = wrap_angle(best[:, 2])
    return MPCResult(u0[q].astype(np.float64), float(cost[q]), best, min(j0 + 1, last), cost)
