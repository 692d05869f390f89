"""The analytic push model: limit surface, contact geometry, pure translation of symmetric pushes, the
sign of the rotation of off-centre ones, sticking vs sliding, Gamma^-1(Gamma(u)) and the MPC with it."""

import math

import numpy as np
import pytest
from unopush.core.analytic_model import (
    AnalyticPushModel,
    GridConfig,
    PushGeometry,
    contact_twist,
    limit_surface,
    push_motions,
)
from unopush.core.contour import Contour
from unopush.core.controls import VIRTUAL_RADIUS_M, control_distance, push_direction
from unopush.core.mpc import MPCConfig
from unopush.core.planner import SamplingPlanner
from unopush.core.trajectories import circle

D_M = 0.005
HALF_BOX = (0.0875, 0.0445)  # built-in D's footprint


def lattice(contains, half: float, spacing: float = 0.005) -> np.ndarray:
    u = np.arange(-half + spacing / 2, half, spacing)
    pts = np.stack(np.meshgrid(u, u, indexing="ij"), axis=-1).reshape(-1, 2)
    return pts[contains(pts)]


def disc_geometry(radius=0.05, mu_pusher=0.0) -> PushGeometry:
    pts = lattice(lambda p: np.hypot(p[:, 0], p[:, 1]) <= radius, radius)
    return PushGeometry(limit_surface(pts, np.ones(len(pts)), 0.4), Contour(discs=[(0.0, 0.0, radius)]),
                        mu_pusher=mu_pusher)


def box_geometry(mu_pusher=0.0) -> PushGeometry:
    hx, hy = HALF_BOX
    pts = lattice(lambda p: (np.abs(p[:, 0]) <= hx) & (np.abs(p[:, 1]) <= hy), hx)
    poly = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return PushGeometry(limit_surface(pts, np.ones(len(pts)), 0.4), Contour(polygons=(poly,)), mu_pusher=mu_pusher)


@pytest.fixture(scope="module")
def box_model() -> AnalyticPushModel:
    return AnalyticPushModel(box_geometry())


def test_limit_surface_of_a_uniform_disc():
    ls = disc_geometry().surface
    assert np.allclose(ls.centre, 0.0, atol=1e-12)
    n = len(lattice(lambda p: np.hypot(p[:, 0], p[:, 1]) <= 0.05, 0.05))
    assert ls.f_max == pytest.approx(0.4 * n)  # weights need not sum to 1: only m_max / f_max matters
    assert ls.m_max / ls.f_max == pytest.approx(2 / 3 * 0.05, rel=0.02)  # mean |r| of a uniform disc
    with pytest.raises(ValueError):
        limit_surface([[0.0, 0.0]], [1.0], 0.4)


def test_first_contact_and_nearest_point():
    square = Contour(polygons=(np.array([[0.05, 0.05], [-0.05, 0.05], [-0.05, -0.05], [0.05, -0.05]]),))  # CW in
    start = np.array([[-0.12, 0.0], [-0.12, 0.0], [-0.12, 0.2], [0.0, 0.0]])
    direction = np.array([[1.0, 0.0], [math.cos(0.3), math.sin(0.3)], [1.0, 0.0], [1.0, 0.0]])
    s = square.first_contact(start, direction, 0.01)
    assert s[0] == pytest.approx(0.06)
    y = math.tan(0.3) * 0.06  # the face x = -0.06 of the grown square is reached at this height
    assert s[1] == pytest.approx(math.hypot(0.06, y))
    assert s[2] == math.inf and s[3] == 0.0
    disc = Contour(discs=[(0.0, 0.0, 0.05)])
    assert disc.first_contact(start[:1], direction[:1], 0.01)[0] == pytest.approx(0.06)
    q, d = square.nearest(np.array([[-0.07, 0.01], [0.07, 0.07]]))
    assert np.allclose(q, [[-0.05, 0.01], [0.05, 0.05]]) and np.allclose(d, [0.02, math.hypot(0.02, 0.02)])


@pytest.mark.parametrize("mu_pusher", [0.0, 0.5])
def test_symmetric_pushes_through_the_centre_translate_by_d(mu_pusher):
    for geom, alphas in ((disc_geometry(mu_pusher=mu_pusher), np.linspace(-3, 3, 7)),
                         (box_geometry(mu_pusher), np.array([0.0, np.pi / 2, np.pi, -np.pi / 2]))):
        U = np.stack([alphas, np.zeros_like(alphas)], axis=1)
        g, touched = push_motions(geom, U)
        assert touched.all()
        assert np.allclose(g[:, :2], D_M * push_direction(U), atol=1e-9)
        assert np.allclose(g[:, 2], 0.0, atol=1e-9)


def test_off_centre_pushes_rotate_against_the_sign_of_beta():
    # the push line passes the centre with moment -R sin(beta): beta > 0 turns the object clockwise
    betas = np.array([-0.2, -0.1, 0.1, 0.2])
    for alpha in (0.0, np.pi / 2, np.pi, -np.pi / 2):
        U = np.stack([np.full(4, alpha), betas], axis=1)
        g, _ = push_motions(box_geometry(), U)
        assert np.all(np.sign(g[:, 2]) == -np.sign(betas)) and np.all(np.abs(g[:, 2]) > 1e-3)
        assert np.allclose(push_motions(disc_geometry(), U)[0][:, 2], 0.0, atol=1e-12)  # frictionless disc
        g_fr, _ = push_motions(disc_geometry(mu_pusher=0.5), U)  # pusher friction turns a disc too
        assert np.all(np.sign(g_fr[:, 2]) == -np.sign(betas))


def test_contact_sticks_inside_the_motion_cone_and_slides_outside():
    p = np.array([[-0.05, 0.02]])        # contact on the back face, above the centre
    normal = np.array([[1.0, 0.0]])
    v = np.array([[1.0, 0.3]])           # pushing in and up along the face
    c2 = 0.03 ** 2
    for mu, sticks in ((2.0, True), (0.1, False)):
        tw = contact_twist(p, normal, v, c2, mu)[0]
        point_velocity = tw[:2] + tw[2] * np.array([-p[0, 1], p[0, 0]])
        assert point_velocity[0] == pytest.approx(1.0)  # the contact never separates nor penetrates
        assert (point_velocity[1] == pytest.approx(0.3)) == sticks
    assert not contact_twist(p, normal, -v, c2, 0.5).any()  # pulling away moves nothing


def test_pushes_that_miss_do_not_move_the_object():
    U = np.array([[0.0, 1.2], [np.pi, -1.2]])  # lines passing the box by
    g, touched = push_motions(box_geometry(), U)
    assert not touched.any() and not g.any()


def test_forward_interpolates_the_exact_motions(box_model):
    rng = np.random.default_rng(0)
    U = np.stack([rng.uniform(-np.pi, np.pi, 500), rng.uniform(-0.3, 0.3, 500)], axis=1)
    err = np.abs(box_model.forward(U) - push_motions(box_model.geometry, U)[0])
    assert np.median(err[:, :2]) < 1e-6 and np.median(err[:, 2]) < 1e-5
    assert np.percentile(err[:, :2], 95) < 1e-4  # 0.1 mm; the rest are controls next to a corner or a miss


def _domain(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-0.25, 0.25, n)], axis=1)


def test_inverse_of_forward_gives_the_same_motion(box_model):
    U = _domain(300, 1)
    G = box_model.forward(U)
    U_back = box_model.inverse(G)
    residual = np.abs(box_model.forward(U_back) - G)
    assert np.percentile(residual[:, :2], 95) < 5e-5 and np.percentile(residual[:, 2], 95) < 1e-3
    assert np.all(np.abs(U_back[:, 1]) <= 0.3) and np.all(np.abs(U_back[:, 0]) <= np.pi)


def test_inverse_of_forward_gives_the_control_when_it_is_unique():
    # frictionless, a push's motion hardly depends on its direction (the force is along the contact
    # normal): many controls give one motion. Pusher friction makes the direction count.
    U = _domain(300, 2)
    for geom, share in ((disc_geometry(mu_pusher=0.5), 0.99), (box_geometry(mu_pusher=0.5), 0.9)):
        model = AnalyticPushModel(geom)
        assert np.mean(control_distance(model.inverse(model.forward(U)), U) < 0.02) > share


def test_tracker_interface_and_an_mpc_plan(box_model):
    assert box_model.refit(box_model.dataset) is box_model and box_model.copy() is box_model
    assert box_model.fit(box_model.dataset, optimise=True) is box_model
    assert len(box_model.dataset) == 0
    assert 0.002 < box_model.typical_step_m < D_M
    ref = circle(0.15).points
    planner = SamplingPlanner(ref, MPCConfig(samples=20, horizon=5))
    result = planner.plan(ref[0], 0, box_model, np.random.default_rng(0))
    assert np.isfinite(result.control).all() and result.cost >= 0
    # the chosen push moves the object along the circle's start direction (+x, the body frame's too)
    g = box_model.forward(result.control[None])[0]
    assert g[0] > 0.5 * box_model.typical_step_m


def test_coarse_grid_and_radius_options():
    model = AnalyticPushModel(PushGeometry(disc_geometry().surface, Contour(discs=[(0.0, 0.0, 0.05)]),
                                           virtual_radius_m=VIRTUAL_RADIUS_M),
                              GridConfig(alpha_points=90, beta_points=21))
    U = np.array([[0.3, 0.0], [2.0, 0.1]])
    assert np.allclose(model.forward(U), push_motions(model.geometry, U)[0], atol=2e-4)
