"""An analytic quasi-static push model: Gamma and Gamma^-1 from the object's true geometry and friction.

The model behind the MPC's ``RolloutModel`` interface when the object is known exactly (the
comparison controller of docs/algorithm.md, "Analytic model"), after Lynch et al. 1992 and Hogan &
Rodriguez 2016:

* **Limit surface.** The table's friction on the support points r_i (weights w_i) is
  approximated by the ellipsoid ``(f/f_max)^2 + (m/m_max)^2 = 1`` about the centre of pressure c:
  ``f_max = mu sum w_i``, ``m_max = mu sum w_i |r_i - c|``. A wrench (f, m) on the object then
  moves it with the body twist at c proportional to ``(f, m / c_ls^2)``, ``c_ls = m_max / f_max``.
* **Contact.** The pusher (a disc of radius ``pusher_radius_m``) starts at ``P = R (cos a, sin a)``
  and moves along ``push_direction(u)`` until it touches the outline (``contour.Contour``); then it
  travels ``push_distance_m`` further on the same line (in the table frame, as the executor does),
  the contact point and normal being recomputed as the object moves.
* **Contact mechanics.** Frictionless pusher (``mu_pusher = 0``): the force is along the contact
  normal, its size set so that the object's contact point keeps up with the pusher along the normal.
  With ``mu_pusher > 0`` the motion cone decides: the contact sticks when the pusher's velocity lies
  between the contact-point velocities of the two friction-cone edges, and slides along the nearer
  edge otherwise.
* **Gamma** interpolates that computation, made once on a grid of controls (``GridConfig``).
* **Gamma^-1** is a numerical solve: the nearest of a grid of controls (alpha x beta) by motion
  (translation in m, rotation weighted by ``rotation_weight_m`` m/rad), then Gauss-Newton steps with
  the grid's Jacobian, keeping the control with the smallest residual.

Pure NumPy/SciPy; body frame of the tracked point (the object origin); m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from unopush.core.contour import Contour
from unopush.core.controls import VIRTUAL_RADIUS_M, push_direction, start_point
from unopush.core.dataset import PushDataset
from unopush.core.se2 import wrap_angle


@dataclass(frozen=True)
class LimitSurface:
    """Ellipsoidal limit surface: centre of pressure (2,) (m, body frame), f_max (N per unit normal
    load), m_max (N m per unit normal load)."""

    centre: np.ndarray
    f_max: float
    m_max: float

    @property
    def c2(self) -> float:
        """``(m_max / f_max)^2`` (m^2): the twist is ``(f, m / c2)`` up to scale."""
        return (self.m_max / self.f_max) ** 2


def limit_surface(points, weights, mu: float) -> LimitSurface:
    """The ellipsoid of support points ``(K, 2)`` (m) with pressure ``weights`` (K,) and table mu."""
    r = np.asarray(points, dtype=float).reshape(-1, 2)
    w = np.asarray(weights, dtype=float).reshape(-1)
    if len(r) != len(w) or not len(w) or (w < 0).any() or w.sum() <= 0:
        raise ValueError("support points need as many non-negative weights with a positive sum")
    if mu <= 0:
        raise ValueError("the table friction coefficient must be positive")
    centre = w @ r / w.sum()
    m_max = mu * float(w @ np.hypot(*(r - centre).T))
    if m_max <= 0:
        raise ValueError("the support points must not all lie at the centre of pressure")
    return LimitSurface(centre, mu * float(w.sum()), m_max)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def _twist_of_force(p: np.ndarray, f: np.ndarray, c2: float) -> tuple[np.ndarray, np.ndarray]:
    """Twist ``(n, 3)`` at the centre of pressure of force ``f`` (n, 2) at ``p`` (n, 2), and the
    velocity ``(n, 2)`` of the object's point p under it."""
    omega = _cross(p, f) / c2
    twist = np.column_stack([f, omega])
    return twist, f + omega[:, None] * np.column_stack([-p[:, 1], p[:, 0]])


def contact_twist(p: np.ndarray, normal: np.ndarray, v: np.ndarray, c2: float, mu_pusher: float) -> np.ndarray:
    """Body twist ``(n, 3)`` at the centre of pressure when the pusher touches the object at ``p``
    (n, 2) (relative to the centre of pressure) with inward unit ``normal`` (n, 2), moving with
    velocity ``v`` (n, 2). Zero where the pusher does not move into the object."""
    vn = (v * normal).sum(axis=1)
    if mu_pusher <= 0.0:
        twist, vel = _twist_of_force(p, normal, c2)
        scale = np.maximum(vn, 0.0) / (vel * normal).sum(axis=1)
        return twist * scale[:, None]
    tangent = np.column_stack([-normal[:, 1], normal[:, 0]])
    twist_l, vel_l = _twist_of_force(p, normal + mu_pusher * tangent, c2)
    twist_r, vel_r = _twist_of_force(p, normal - mu_pusher * tangent, c2)
    det = _cross(vel_l, vel_r)
    a = _cross(v, vel_r) / det          # v = a vel_l + b vel_r (Cramer)
    b = _cross(vel_l, v) / det
    stick = (a >= 0) & (b >= 0)
    edge_twist = np.where((a < 0)[:, None], twist_r, twist_l)
    edge_vel = np.where((a < 0)[:, None], vel_r, vel_l)
    slide = edge_twist * (vn / (edge_vel * normal).sum(axis=1))[:, None]
    twist = np.where(stick[:, None], a[:, None] * twist_l + b[:, None] * twist_r, slide)
    return np.where((vn > 0)[:, None], twist, 0.0)


@dataclass(frozen=True)
class PushGeometry:
    """What a push needs besides the controls: the outline, the pusher, the executor's lengths (m)."""

    surface: LimitSurface
    contour: Contour
    mu_pusher: float = 0.0
    pusher_radius_m: float = 0.01
    push_distance_m: float = 0.005
    virtual_radius_m: float = VIRTUAL_RADIUS_M
    max_approach_m: float = 0.12
    steps: int = 10

    def __post_init__(self):
        if self.pusher_radius_m <= 0 or self.push_distance_m <= 0 or self.steps < 1:
            raise ValueError("the pusher radius, push distance and step count must be positive")


def _origin_velocity(geom: PushGeometry, pose: np.ndarray, centre: np.ndarray, direction: np.ndarray,
                     ds: float) -> np.ndarray:
    """Table-frame velocity ``(n, 3)`` of the object origin (x, y, theta) per metre of pusher travel
    along ``direction`` (n, 2), the object at ``pose`` (n, 3) and the pusher centre at ``centre``
    (n, 2) (both in the start's body frame). A drift off the contact (a gap or a penetration left by
    the integration) is corrected over ``ds`` metres of travel."""
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    rel = centre - pose[:, :2]
    body = np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]])
    v = np.column_stack([c * direction[:, 0] + s * direction[:, 1], -s * direction[:, 0] + c * direction[:, 1]])
    q, dist = geom.contour.nearest(body)
    normal = (q - body) / np.maximum(dist, 1e-12)[:, None]
    v += normal * ((geom.pusher_radius_m - dist) / ds)[:, None]
    cop = geom.surface.centre
    tw = contact_twist(q - cop, normal, v, geom.surface.c2, geom.mu_pusher)
    vx, vy = tw[:, 0] + tw[:, 2] * cop[1], tw[:, 1] - tw[:, 2] * cop[0]  # moved from the centre of pressure
    return np.column_stack([c * vx - s * vy, s * vx + c * vy, tw[:, 2]])


def push_motions(geom: PushGeometry, U) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame motions ``(n, 3)`` (m, m, rad) of the controls ``U`` (n, 2) and which of them touch
    the object (n,) (the others give zero motion). Midpoint rule over ``geom.steps`` steps of travel."""
    U = np.asarray(U, dtype=float).reshape(-1, 2)
    start, direction = start_point(U, geom.virtual_radius_m), push_direction(U)
    s_hit = geom.contour.first_contact(start, direction, geom.pusher_radius_m)
    touched = s_hit <= geom.max_approach_m
    hit = start + direction * np.where(touched, s_hit, 0.0)[:, None]
    pose = np.zeros((len(U), 3))
    ds = geom.push_distance_m / geom.steps
    for k in range(geom.steps):
        half = pose + _origin_velocity(geom, pose, hit + direction * (k * ds), direction, ds) * (ds / 2)
        pose += _origin_velocity(geom, half, hit + direction * ((k + 0.5) * ds), direction, ds) * ds
    pose[~touched] = 0.0
    pose[:, 2] = wrap_angle(pose[:, 2])  # poses in the start's body frame: X_before^-1 X_after already
    return pose, touched


@dataclass(frozen=True)
class GridConfig:
    """The control grid of the model (alpha_points x beta_points, beta within +-beta_limit_rad) on
    which ``push_motions`` is evaluated once; Gamma interpolates it. Gamma^-1: the rotation's weight
    in the motion distance (m/rad) and its Gauss-Newton steps. ``typical_step_m`` is the median
    translation of the grid pushes with |beta| <= explore_beta_rad (the exploration's range)."""

    alpha_points: int = 360
    beta_points: int = 61
    beta_limit_rad: float = 0.3
    rotation_weight_m: float = 0.02
    newton_steps: int = 2
    explore_beta_rad: float = 0.2


class AnalyticPushModel:
    """Gamma and Gamma^-1 of ``push_motions`` (module doc): a ``RolloutModel`` with perfect knowledge.

    ``push_motions`` costs about 20 ms for 50 controls, the MPC calls Gamma and Gamma^-1 20 times a
    plan: so it is evaluated once on a grid (1 degree x 0.01 rad by default) and Gamma interpolates
    it bilinearly (alpha periodic, beta clipped to the grid), Gamma^-1 searches it. ``refit`` / ``fit``
    keep the model (nothing is learned) and ``copy`` returns the model itself (it never changes), so
    the ``Tracker`` and the service's re-optimiser use it like ``PushModels``.
    """

    def __init__(self, geometry: PushGeometry, grid: GridConfig | None = None, metadata: dict | None = None):
        self.geometry = geometry
        self.grid = cfg = grid or GridConfig()
        self.metadata = dict(metadata or {})
        self._dataset = PushDataset()
        alphas = -np.pi + 2 * np.pi * np.arange(cfg.alpha_points) / cfg.alpha_points
        betas = np.linspace(-cfg.beta_limit_rad, cfg.beta_limit_rad, cfg.beta_points)
        self._cell = np.array([2 * np.pi / cfg.alpha_points, betas[1] - betas[0]])
        nodes = np.stack(np.meshgrid(alphas, betas, indexing="ij"), axis=-1).reshape(-1, 2)
        motions, touched = push_motions(geometry, nodes)
        self._motions = motions.reshape(len(alphas), len(betas), 3)
        self._weights = np.array([1.0, 1.0, cfg.rotation_weight_m])
        self._node_u, self._node_g = nodes[touched], motions[touched]
        self._node_jacobian = _grid_jacobian(self._motions, self._cell).reshape(-1, 3, 2)[touched]
        self._tree = cKDTree(self._node_g * self._weights)
        explored = touched & (np.abs(nodes[:, 1]) <= cfg.explore_beta_rad + 1e-12)
        self._typical_step = float(np.median(np.hypot(motions[explored, 0], motions[explored, 1])))

    @classmethod
    def from_pressure(cls, points, weights, mu_table: float, mu_pusher: float, contour: Contour,
                      grid: GridConfig | None = None, metadata: dict | None = None, **geometry) -> AnalyticPushModel:
        """The model of support ``points`` (K, 2) with pressure ``weights`` (K,), the friction
        coefficients and the outline; ``geometry`` the other ``PushGeometry`` fields."""
        surface = limit_surface(points, weights, mu_table)
        return cls(PushGeometry(surface, contour, mu_pusher=mu_pusher, **geometry), grid, metadata)

    # -- the Tracker's model interface --------------------------------------------------------
    @property
    def typical_step_m(self) -> float:
        """Median translation (m) of the touching grid pushes with |beta| <= explore_beta_rad."""
        return self._typical_step

    @property
    def dataset(self) -> PushDataset:
        """An empty data set: the tracker's own samples are kept by the tracker, never used here."""
        return self._dataset

    def refit(self, dataset: PushDataset) -> AnalyticPushModel:
        return self

    def fit(self, dataset: PushDataset, optimise: bool = True, rng=None) -> AnalyticPushModel:
        return self

    def copy(self) -> AnalyticPushModel:
        return self

    # -- Gamma and Gamma^-1 --------------------------------------------------------------------
    def forward(self, U) -> np.ndarray:
        """Gamma: controls ``(n, 2)`` (rad) -> body-frame motions ``(n, 3)`` (m, m, rad), interpolated."""
        U = np.asarray(U, dtype=float).reshape(-1, 2)
        A, B = self._motions.shape[:2]
        fa = (U[:, 0] + np.pi) / self._cell[0]
        fb = np.clip((U[:, 1] + self.grid.beta_limit_rad) / self._cell[1], 0.0, B - 1.0)
        ia, ib = np.floor(fa), np.minimum(np.floor(fb), B - 2)
        ta, tb = (fa - ia)[:, None], (fb - ib)[:, None]
        i0, j0 = ia.astype(int) % A, ib.astype(int)
        i1, j1 = (i0 + 1) % A, j0 + 1
        m = self._motions
        return ((1 - ta) * ((1 - tb) * m[i0, j0] + tb * m[i0, j1])
                + ta * ((1 - tb) * m[i1, j0] + tb * m[i1, j1]))

    def inverse(self, G) -> np.ndarray:
        """Gamma^-1: body-frame motions ``(n, 3)`` -> controls ``(n, 2)`` (alpha in (-pi, pi], beta
        within the grid's range) whose motions are nearest in the weighted distance."""
        G = np.asarray(G, dtype=float).reshape(-1, 3)
        w2 = self._weights ** 2
        node = self._tree.query(G * self._weights)[1]
        J = self._node_jacobian[node]                                   # (n, 3, 2)
        normal = np.einsum("nki,k,nkj->nij", J, w2, J) + 1e-12 * np.eye(2)
        best_u, r = self._node_u[node].copy(), G - self._node_g[node]
        best_cost = (r ** 2 * w2).sum(axis=1)
        u, lim = best_u.copy(), self.grid.beta_limit_rad
        for _ in range(self.grid.newton_steps):
            step = np.linalg.solve(normal, np.einsum("nki,k,nk->ni", J, w2, r)[..., None])[..., 0]
            u = u + np.clip(step, -self._cell, self._cell)
            u[:, 1] = np.clip(u[:, 1], -lim, lim)
            r = G - self.forward(u)
            cost = (r ** 2 * w2).sum(axis=1)
            better = cost < best_cost
            best_u[better], best_cost[better] = u[better], cost[better]
        best_u[:, 0] = wrap_angle(best_u[:, 0])
        return best_u


def _grid_jacobian(motions: np.ndarray, cell: np.ndarray) -> np.ndarray:
    """d motion / d (alpha, beta) ``(A, B, 3, 2)`` by central differences on the grid (alpha periodic,
    beta one-sided at its ends)."""
    d_alpha = (np.roll(motions, -1, axis=0) - np.roll(motions, 1, axis=0)) / (2 * cell[0])
    d_beta = np.gradient(motions, cell[1], axis=1)
    return np.stack([d_alpha, d_beta], axis=-1)
