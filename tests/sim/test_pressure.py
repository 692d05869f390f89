"""Support points at a density per area over the footprint, and the lift-off pressure whose centre is
the centre of mass."""

from __future__ import annotations

import numpy as np
import pytest
from unopush_sim.footprint import Region, lattice
from unopush_sim.pressure import (
    DEFAULT_SPACING_M,
    MAX_SUPPORT_POINTS,
    PressureError,
    centred_weights,
    inside_hull,
    support_points,
)


def _rect(x0, y0, x1, y1):
    return Region(polygon=np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float))


def test_points_per_area_not_per_part():
    small, large = _rect(-0.03, -0.03, 0.03, 0.03), _rect(-0.1, -0.04, 0.1, 0.04)
    s = DEFAULT_SPACING_M
    assert len(support_points([small])) == round(0.06 * 0.06 / s**2)  # 144
    assert len(support_points([large])) == round(0.2 * 0.08 / s**2)   # 640


def test_overlapping_parts_are_counted_once():
    bar, stem = _rect(-0.1, 0.0, 0.1, 0.06), _rect(-0.03, -0.1, 0.03, 0.06)  # the stem overlaps the bar
    pts = support_points([bar, stem])
    assert len(np.unique(pts.round(9), axis=0)) == len(pts)
    union_area = 0.2 * 0.06 + 0.06 * 0.1
    assert len(pts) * DEFAULT_SPACING_M**2 == pytest.approx(union_area, rel=1e-9)


def test_disc_lattice_is_symmetric_and_covers_the_disc():
    disc = Region(centre=(0.0, 0.0), radius=0.05)
    pts = lattice([disc], 0.005)
    np.testing.assert_allclose(pts.mean(axis=0), [0, 0], atol=1e-15)
    assert len(pts) * 0.005**2 == pytest.approx(np.pi * 0.05**2, rel=0.02)
    assert (np.hypot(pts[:, 0], pts[:, 1]) <= 0.05).all()


def test_default_spacing_grows_for_large_footprints_an_explicit_one_is_refused():
    big = _rect(-0.5, -0.5, 0.5, 0.5)
    assert len(support_points([big])) <= MAX_SUPPORT_POINTS
    with pytest.raises(PressureError, match="coarser"):
        support_points([big], 0.005)


def test_centred_weights_are_the_linear_pressure_when_it_is_non_negative():
    pts = support_points([_rect(-0.05, -0.03, 0.05, 0.03)])
    com = np.array([0.004, -0.003])
    w = centred_weights(pts, com)
    np.testing.assert_allclose(w @ pts, com, atol=1e-12)
    # affine in position: w = a + b . r fits exactly
    design = np.column_stack([np.ones(len(pts)), pts])
    coef, *_ = np.linalg.lstsq(design, w, rcond=None)
    np.testing.assert_allclose(design @ coef, w, atol=1e-15)
    assert w.min() > 0


@pytest.mark.parametrize("fraction", [0.5, 0.8, 0.95])
def test_centred_weights_reach_far_centres_with_lift_off(fraction):
    pts = support_points([_rect(-0.1, -0.04, 0.1, 0.04)])
    com = fraction * np.array([0.0975, 0.0375])  # towards the corner support point
    w = centred_weights(pts, com)
    assert (w >= 0).all() and w.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(w @ pts, com, atol=1e-9)
    assert (w == 0).sum() > 0, "that far off, part of the footprint lifts off"


def test_centred_weights_refuse_a_centre_outside_the_points_hull():
    pts = support_points([_rect(-0.05, -0.03, 0.05, 0.03)])
    assert inside_hull(pts, np.array([0.047, 0.0])) and not inside_hull(pts, np.array([0.049, 0.0]))
    with pytest.raises(PressureError):
        centred_weights(pts, np.array([0.049, 0.0]))
