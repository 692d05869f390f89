"""The analytic model of object specs: the outline at the push height, no PyBullet needed, and long
free-pusher pushes in PyBullet (``physics_check.body_frame_push``) against the model's prediction."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from unopush.core.analytic_model import PushGeometry, push_motions
from unopush_sim import random_objects
from unopush_sim import spec as specs
from unopush_sim.analytic import analytic_model_for, analytic_model_from_data, contour_of
from unopush_sim.physics_check import body_frame_push

PUSH_M = 0.1 - 0.003    # body_frame_push: 2 s at 0.05 m/s from 3 mm behind the object
# the quasi-static model against PyBullet's dynamic contact (observed: <= 6.3 mm and 1.5 degrees on X, A, D)
TRANSLATION_TOL_M = 0.008
ROTATION_TOL_RAD = math.radians(2.5)


def test_outlines_of_the_builtins():
    a = contour_of(specs.load_builtin("A"))
    assert np.allclose(a.discs, [[0.0, 0.0, 0.08]]) and not a.polygons
    b = contour_of(specs.load_builtin("B"))
    assert not len(b.discs) and np.allclose(np.abs(b.polygons[0]), [0.1, 0.0425])
    c = contour_of(specs.load_builtin("C"))  # the head (above the pusher) is not touched
    assert len(c.polygons) == 1 and np.allclose(np.abs(c.polygons[0]), [0.04, 0.0525])


def test_outline_of_a_mesh_is_its_hull_cut_at_the_push_height(tmp_path):
    prism = random_objects.random_objects(3, len(random_objects.KINDS))[random_objects.KINDS.index("prism")]
    spec = specs.load_spec_file(random_objects.write_objects([prism], tmp_path)[0])
    outline = contour_of(spec)
    (mesh,) = [p for p in spec.parts if p.kind == "mesh"]
    assert len(outline.polygons) == 1
    xy = outline.polygons[0]
    c, s = math.cos(mesh.yaw_rad), math.sin(mesh.yaw_rad)
    verts = mesh.mesh_vertices[:, :2] @ np.array([[c, s], [-s, c]]) + np.array(mesh.offset_m[:2])
    assert np.all(xy.min(axis=0) >= verts.min(axis=0) - 1e-9) and np.all(xy.max(axis=0) <= verts.max(axis=0) + 1e-9)
    model = analytic_model_for(spec)
    assert 0.0 < model.typical_step_m <= 0.005


def test_the_service_builds_it_without_pybullet():
    code = ("import sys; sys.modules['pybullet'] = None; sys.modules['pybullet_data'] = None\n"
            "import unopush.service.models_phase\n"
            "from unopush_sim.analytic import analytic_model_from_data\n"
            "from unopush_sim.spec import builtin_spec_data\n"
            "m = analytic_model_from_data(builtin_spec_data('D'))\n"
            "assert 'pybullet' not in {k for k, v in sys.modules.items() if v is not None}\n"
            "print(m.metadata['object'])\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "D"


def test_a_bad_spec_is_a_spec_error():
    with pytest.raises(specs.SpecError, match="parts"):
        analytic_model_from_data({"name": "bad", "parts": [], "mass_kg": 1.0})


def _long_push(name: str, offset_y_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(PyBullet, model) body-frame motions of body_frame_push's push along +x, offset_y_m off centre."""
    spec = specs.load_builtin(name)
    sim = np.array(body_frame_push(spec, 0.0, offset_y_m=offset_y_m))
    model = analytic_model_for(spec)
    geom = PushGeometry(**{**model.geometry.__dict__, "push_distance_m": PUSH_M, "max_approach_m": 1.0, "steps": 100})
    beta = math.asin(offset_y_m / geom.virtual_radius_m)  # the line y = offset_y_m, direction +x
    return sim, push_motions(geom, np.array([[math.pi - beta, beta]]))[0][0]


@pytest.mark.parametrize("name", ["X", "A", "D"])
@pytest.mark.parametrize("offset_y_m", [0.015, -0.03])
def test_long_pushes_match_pybullet(name, offset_y_m):
    sim, model = _long_push(name, offset_y_m)
    assert np.hypot(*(sim[:2] - model[:2])) < TRANSLATION_TOL_M
    assert abs(sim[2] - model[2]) < ROTATION_TOL_RAD


def test_offset_pressure_turns_the_same_way_as_pybullet():
    # C's centre of mass (and pressure) is off the footprint's centre with a lift-off pressure: the
    # ellipsoid about the centre of pressure turns the object the right way but about a third less
    # over a 0.1 m push (docs/algorithm.md, "Analytic model")
    sim, model = _long_push("C", 0.0)
    assert np.sign(sim[2]) == np.sign(model[2]) and abs(model[2]) > 0.5 * abs(sim[2])
