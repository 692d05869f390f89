"""The sim camera's two rasterisers (render.py) on real PyBullet: the choice and its fallback, the EGL
tag and intrinsics, EGL from a physics thread, and the sidecar's poses from both renderers' frames.
EGL cases are skipped when the eglRenderer plugin cannot load here."""

from __future__ import annotations

import json
import logging
import math
import os
import signal
import subprocess
import threading
import time
from dataclasses import replace

import cv2
import numpy as np
import pytest
import zenoh
from unopush.bench.perception import BINARY
from unopush.errors import ConfigError
from unopush.protocol import CameraInfo
from unopush_sim import render
from unopush_sim import spec as specs
from unopush_sim.config import CameraConfig, SceneConfig
from unopush_sim.scene import Scene

from tests.support.camera_probe import square_centroid_bias
from tests.support.processes import BIN, REPO, ManagedProcess, unopush

# The sidecar's poses from EGL frames against those from TinyRenderer frames of the same scenes. Each
# renderer's per-frame error against the truth is 0.05-0.5 mm (rasterisation), so frame by frame they
# differ by up to ~0.6 mm: what must not grow by more than 0.1 mm (0.1 deg) from TinyRenderer to EGL is
# the error's mean size, its bias (mean vector) and its mean yaw (measured over these 15 frames: tiny
# 0.29 mm, bias (0.11, 0.14) mm, 0.13 deg; EGL 0.23 mm, (0.03, 0.09) mm, 0.05 deg).
AGREEMENT_MM = 0.1
AGREEMENT_DEG = 0.1
TRUTH_POS_MAX_MM = 0.6            # every frame of each renderer against the ground truth
CENTROID_BIAS_PX = 0.15           # as tests/sim/test_physics.py for the TinyRenderer
POSES = [(0.03, -0.04, 0.4), (-0.12, 0.15, -2.4), (0.10, 0.08, 1.9)]


def _egl_skip_reason() -> str | None:
    try:
        sc = Scene(replace(SceneConfig(), renderer="egl"))
    except ConfigError as exc:
        return f"PyBullet's EGL renderer cannot load here: {exc}"
    sc.close()
    return None


EGL_SKIP = _egl_skip_reason()
needs_egl = pytest.mark.skipif(EGL_SKIP is not None, reason=EGL_SKIP or "")


def scene_with(renderer: str) -> Scene:
    return Scene(replace(SceneConfig(), renderer=renderer))


@pytest.fixture(scope="module")
def egl_scene():
    if EGL_SKIP is not None:
        pytest.skip(EGL_SKIP)
    sc = scene_with("egl")
    yield sc
    sc.close()


@pytest.fixture(scope="module")
def tiny_scene():
    sc = scene_with("tiny")
    yield sc
    sc.close()


# -- the choice --------------------------------------------------------------------------------------


def test_tiny_is_used_when_forced():
    sc = scene_with("tiny")
    try:
        assert sc.renderer == render.TINY and sc.renderer.plugin == -1
        assert sc.camera_model(sc.cfg.camera)["cx"] == sc.cfg.camera.width / 2  # the TinyRenderer's principal point
    finally:
        sc.close()


def test_auto_falls_back_to_tiny_with_one_log_line_when_the_plugin_is_missing(monkeypatch, caplog):
    monkeypatch.setattr(render, "_egl_plugin_path", lambda: None)
    with caplog.at_level(logging.WARNING, logger="unopush_sim.render"):
        sc = scene_with("auto")
    try:
        assert sc.renderer.name == "tiny"
        lines = [r.getMessage() for r in caplog.records if r.name == "unopush_sim.render"]
        assert len(lines) == 1 and "TinyRenderer" in lines[0] and "eglRenderer" in lines[0], lines
    finally:
        sc.close()


def test_forced_egl_without_the_plugin_is_a_config_error(monkeypatch):
    monkeypatch.setattr(render, "_egl_plugin_path", lambda: None)
    with pytest.raises(ConfigError, match="renderer egl"):
        scene_with("egl")


def test_an_unknown_renderer_is_a_config_error():
    with pytest.raises(ConfigError, match="auto, egl, tiny"):
        render.open_renderer(-1, "vulkan", CameraConfig())  # type: ignore[arg-type]


def test_auto_renders_frames_larger_than_the_plugin_window_with_tiny(caplog):
    big = replace(SceneConfig(), camera=replace(CameraConfig(), width=1280, height=960))
    with caplog.at_level(logging.WARNING, logger="unopush_sim.render"):
        sc = Scene(big)
    try:
        assert sc.renderer.name == "tiny"
        assert any("exceeds" in r.getMessage() for r in caplog.records)
    finally:
        sc.close()


# -- the EGL image ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("which", ["egl", "tiny"])
def test_intrinsics_project_a_known_point_onto_the_render(which, request):
    """Centroids of small black squares on the table against their projection through camera_model."""
    bias = square_centroid_bias(request.getfixturevalue(f"{which}_scene"), 10)
    assert (bias < CENTROID_BIAS_PX).all(), bias


def _aruco(img: np.ndarray) -> tuple[list[int], np.ndarray | None]:
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11),
                                  cv2.aruco.DetectorParameters())
    corners, ids, _ = det.detectMarkers(img)
    return ([] if ids is None else list(ids.ravel())), (corners[0][0] if ids is not None else None)


@needs_egl
@pytest.mark.parametrize("name", specs.builtin_names())
def test_egl_tag_is_a_true_apriltag_at_the_tiny_tags_corners(egl_scene, tiny_scene, name):
    """Not blank, the right id, the corners in the same order within a pixel (cv2.aruco's corners are
    whole pixels; the sidecar test below compares poses precisely)."""
    spec = specs.load_builtin(name)
    found = {}
    for sc in (egl_scene, tiny_scene):
        sc.load_object(spec, POSES[0])
        ids, corners = _aruco(sc.render(sc.cfg.camera))
        assert ids == [spec.tag.id], sc.renderer.name
        found[sc.renderer.name] = corners
    assert np.abs(found["egl"] - found["tiny"]).max() <= 1.5, found


@needs_egl
def test_egl_renders_from_the_thread_that_made_the_scene():
    """As the endpoint's physics thread does: scene, render and close in a thread of their own."""
    out: dict = {}

    def physics() -> None:
        sc = scene_with("egl")
        try:
            sc.load_object(specs.load_builtin("A"), POSES[1])
            out["ids"] = _aruco(sc.render(sc.cfg.camera))[0]
        finally:
            sc.close()

    t = threading.Thread(target=physics, name="physics")
    t.start()
    t.join(60)
    assert out.get("ids") == [specs.load_builtin("A").tag.id]


@needs_egl
@pytest.mark.integration
def test_sim_on_egl_exits_cleanly_on_sigterm(router_endpoint, keys):
    proc = unopush("sim", "--connect", router_endpoint, "--prefix", keys.prefix, "--renderer", "egl",
                   "--lockstep-timeout-s", "0", name="sim").start()
    time.sleep(1.0)  # rendering frames
    proc.signal(signal.SIGTERM)
    assert proc.proc.wait(20) == 0, proc.output()


@pytest.mark.integration
def test_sim_with_egl_forced_where_it_cannot_load_exits_2(router_endpoint, keys):
    argv = [str(BIN / "unopush"), "sim", "--connect", router_endpoint, "--prefix", keys.prefix, "--renderer", "egl",
            "--camera-width", "1280", "--camera-height", "960"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120, cwd=REPO)
    assert done.returncode == 2, done.stdout + done.stderr
    assert "unopush sim: renderer egl: 1280 x 960 exceeds" in done.stderr, done.stderr
    assert "READY" not in done.stdout


def test_an_unknown_renderer_in_the_environment_exits_2():
    done = subprocess.run([str(BIN / "unopush"), "sim"], capture_output=True, text=True, timeout=60, cwd=REPO,
                          env={**os.environ, "UNOPUSH_SIM_RENDERER": "vulkan"})
    assert done.returncode == 2 and "UNOPUSH_SIM_RENDERER='vulkan'" in done.stderr, done.stderr


# -- the sidecar on both renderers' frames -------------------------------------------------------------


class _Poses:
    def __init__(self, session: zenoh.Session, key: str):
        self.by_seq: dict[int, dict] = {}
        self.cond = threading.Condition()
        self.sub = session.declare_subscriber(key, self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        m = json.loads(sample.payload.to_bytes())
        with self.cond:
            self.by_seq[m["seq"]] = m
            self.cond.notify_all()

    def wait(self, seq: int, timeout: float = 10.0) -> dict | None:
        with self.cond:
            self.cond.wait_for(lambda: seq in self.by_seq, timeout)
            return self.by_seq.get(seq)


def _info(scene: Scene) -> bytes:
    cam, m = scene.cfg.camera, scene.camera_model(scene.cfg.camera)
    return CameraInfo(camera=cam.name, width=cam.width, height=cam.height, fx=m["fx"], fy=m["fy"], cx=m["cx"],
                      cy=m["cy"], table_from_camera=[float(v) for v in m["table_from_camera"].ravel()]).to_bytes()


def _sidecar_pose(session, keys, pub, poses: _Poses, scene: Scene, img: np.ndarray, seq: int) -> dict:
    session.put(keys.camera_info("top"), _info(scene))
    time.sleep(0.2)  # the camera info lands before the frame
    h, w = img.shape
    hdr = {"schema": 1, "camera": "top", "seq": seq, "stamp_s": 0.05 * seq, "publish_wall_s": time.time(),
           "width": w, "height": h, "encoding": "mono8", "step": w}
    pub.put(img.tobytes(), attachment=json.dumps(hdr).encode())
    m = poses.wait(seq)
    assert m is not None, f"no pose for frame {seq}"
    return m


def _error(m: dict, truth: tuple[float, float, float]) -> tuple[float, float, float]:
    return m["x"] - truth[0], m["y"] - truth[1], math.remainder(m["theta"] - truth[2], 2 * math.pi)


@needs_egl
@pytest.mark.integration
@pytest.mark.skipif(not BINARY.exists(), reason=f"uno-perception not built at {BINARY} (make cpp)")
def test_sidecar_poses_from_egl_and_tiny_frames_agree(router_endpoint, session, keys, egl_scene, tiny_scene):
    poses = _Poses(session, keys.object_pose)
    pub = session.declare_publisher(keys.camera_image("top"), congestion_control=zenoh.CongestionControl.BLOCK)
    argv = [str(BINARY), "--connect", router_endpoint, "--prefix", keys.prefix, "--camera", "top",
            "--tags", str(REPO / "deploy" / "tags.json"), "--no-roi", "--max-jump-mm", "1000", "--max-jump-deg", "360"]
    rows = []
    with ManagedProcess(argv, name="uno-perception", ready_timeout_s=30):
        deadline = time.monotonic() + 10
        while not pub.matching_status.matching:
            assert time.monotonic() < deadline, "the sidecar's frame subscriber never matched"
            time.sleep(0.02)
        seq = 0
        for name in specs.builtin_names():
            spec = specs.load_builtin(name)
            for pose in POSES:
                got = {}
                for sc in (tiny_scene, egl_scene):
                    sc.load_object(spec, pose)
                    seq += 1
                    got[sc.renderer.name] = _sidecar_pose(session, keys, pub, poses, sc, sc.render(sc.cfg.camera), seq)
                st = tiny_scene.object_state()
                rows.append((name, pose, got["tiny"], got["egl"], (st.x, st.y, st.theta)))
    errors = {which: np.array([_error(row[k], row[4]) for row in rows]) for which, k in (("tiny", 2), ("egl", 3))}
    for name, pose, tiny, egl, _ in rows:
        assert tiny["object"] == egl["object"] == name, f"{name} at {pose}: tiny {tiny}, egl {egl}"
    summary = {w: {"mean_mm": 1e3 * np.hypot(e[:, 0], e[:, 1]).mean(), "max_mm": 1e3 * np.hypot(e[:, 0], e[:, 1]).max(),
                   "bias_mm": 1e3 * e[:, :2].mean(0), "mean_yaw_deg": math.degrees(np.abs(e[:, 2]).mean())}
               for w, e in errors.items()}
    tiny, egl = summary["tiny"], summary["egl"]
    assert tiny["max_mm"] < TRUTH_POS_MAX_MM and egl["max_mm"] < TRUTH_POS_MAX_MM, summary
    assert egl["mean_mm"] <= tiny["mean_mm"] + AGREEMENT_MM, summary
    assert np.linalg.norm(egl["bias_mm"]) <= np.linalg.norm(tiny["bias_mm"]) + AGREEMENT_MM, summary
    assert egl["mean_yaw_deg"] <= tiny["mean_yaw_deg"] + AGREEMENT_DEG, summary
