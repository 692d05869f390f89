"""Physics and rendering without Zenoh: isotropic friction, the limiter, the tag and the intrinsics."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from unopush_sim import random_objects
from unopush_sim import spec as specs
from unopush_sim.config import SceneConfig
from unopush_sim.friction import friction_wrench
from unopush_sim.physics_check import body_frame_push
from unopush_sim.scene import Scene, apriltag_image

from tests.support.camera_probe import project, square_centroid_bias

POS_ATOL_M = 1e-4      # 0.1 mm
ANG_ATOL_RAD = math.radians(0.1)
PIX_ATOL = 1.0
WORLD_YAWS_DEG = range(0, 91, 15)
RANDOM_SEED = 7  # one generated object of each kind (box, cylinder, L, T, prism)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("generated")
    return random_objects.write_objects(random_objects.random_objects(RANDOM_SEED, len(random_objects.KINDS)), out)


def _assert_invariant(spec):
    runs = np.array([body_frame_push(spec, math.radians(y)) for y in WORLD_YAWS_DEG])
    assert np.ptp(runs[:, 0]) < POS_ATOL_M and np.ptp(runs[:, 1]) < POS_ATOL_M
    assert np.ptp(runs[:, 2]) < ANG_ATOL_RAD
    return runs


@pytest.mark.parametrize("name", specs.builtin_names())
def test_body_frame_push_is_invariant_to_world_yaw(name):
    runs = _assert_invariant(specs.load_builtin(name))
    assert runs[0, 0] > 0.03, "the push must move the object"


@pytest.mark.parametrize("index", range(len(random_objects.KINDS)))
def test_body_frame_push_of_generated_objects_is_invariant_to_world_yaw(generated, index):
    runs = _assert_invariant(specs.load_spec_file(generated[index]))
    assert math.hypot(runs[0, 0], runs[0, 1]) > 0.03, "the push must move the object"


def test_friction_limiter_never_reverses_the_twist():
    xy = np.array([[0.05, 0.0], [-0.05, 0.0], [0.0, 0.05], [0.0, -0.05]])
    w = np.full(4, 0.25)
    for v, om in [((1e-4, 0.0), 0.0), ((0.0, 0.0), 1e-3), ((0.3, 0.1), 0.5)]:
        fw = friction_wrench(points_xy=xy, weights=w, mu=np.full(4, 0.5), com_xy=np.zeros(2),
                             v_com_xy=np.array(v), omega_z=om, mass=0.5, izz=1e-3, dt=1 / 240, v_reg=1e-3)
        v_after = np.array(v) + fw.force_xy / 0.5 / 240
        om_after = om + fw.torque_z / 1e-3 / 240
        assert np.dot(v_after, v) >= -1e-15
        assert om_after * om >= -1e-15
        assert np.linalg.norm(fw.force_xy) <= 0.5 * 0.5 * 9.81 + 1e-9


def test_apriltag_image_is_the_aruco_marker_rotated():
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    marker = cv2.aruco.generateImageMarker(d, 3, 8 * 16, borderBits=1)
    img = apriltag_image(3)
    assert img.shape == (160, 160)
    np.testing.assert_array_equal(img[16:-16, 16:-16], np.rot90(marker, 2))
    assert (img[:16] == 255).all()


@pytest.fixture(scope="module")
def scene():
    sc = Scene(SceneConfig())
    yield sc
    sc.close()


def test_intrinsics_project_a_known_point_onto_the_render(scene):
    """Centroids of small black squares on the table against their projection (bias < 0.15 px)."""
    bias = square_centroid_bias(scene, 16)
    assert (bias < 0.15).all(), bias


@pytest.mark.parametrize("name", specs.builtin_names())
def test_rendered_tag_is_a_true_apriltag_where_the_truth_says(scene, name):
    _assert_tag_rendered_where_the_truth_says(scene, specs.load_builtin(name))


@pytest.mark.parametrize("index", range(len(random_objects.KINDS)))
def test_rendered_tag_of_generated_objects_is_where_the_truth_says(scene, generated, index):
    _assert_tag_rendered_where_the_truth_says(scene, specs.load_spec_file(generated[index]))


def _assert_tag_rendered_where_the_truth_says(scene, spec):
    pose = (0.03, -0.04, 0.4)
    scene.load_object(spec, pose)
    cam = SceneConfig().camera
    img = scene.render(cam)
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11),
                                  cv2.aruco.DetectorParameters())
    corners, ids, _ = det.detectMarkers(img)
    assert ids is not None and list(ids.ravel()) == [spec.tag.id]
    c = corners[0][0]
    assert np.linalg.norm(c[0] - c[2]) / math.sqrt(2) >= 35, "tag must be at least 35 px across"
    model = scene.camera_model(cam)
    st = scene.object_state()
    z = spec.tag_height_m
    rot = np.array([[math.cos(st.theta), -math.sin(st.theta)], [math.sin(st.theta), math.cos(st.theta)]])
    centre = np.array([st.x, st.y]) + rot @ np.array(spec.tag.offset_xy_m)
    h = spec.tag.size_m / 2
    # cv2.aruco's corners 0..3 are (+h,+h), (-h,+h), (-h,-h), (+h,-h) of the AprilTag frame
    # (x along the object x axis, y along the object's -y axis, z into the object); tags here have yaw 0
    assert spec.tag.yaw_rad == 0
    for corner, (a, b) in zip(c, [(h, h), (-h, h), (-h, -h), (h, -h)], strict=True):
        xy = centre + rot @ np.array([a, -b])
        assert np.linalg.norm(corner - project(model, (*xy, z))) < 2 * PIX_ATOL
    assert np.linalg.norm(c.mean(axis=0) - project(model, (*centre, z))) < PIX_ATOL
