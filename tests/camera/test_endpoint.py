"""`unopush camera` against a real router: replays of rendered tag scenes reach the real C++ sidecar,
which turns them into poses of the rendered truth; headers, info, status, liveliness and shutdown."""

from __future__ import annotations

import math
import signal
import threading
import time

import cv2
import numpy as np
import pytest
import zenoh
from unopush.bench.perception import BINARY, SynthCamera, apriltag_texture, render_tag, tags_file
from unopush.calibration.files import Intrinsics, TableCalibration, write_intrinsics, write_table
from unopush.protocol import CameraInfo, ComponentStatus, ImageHeader, ObjectPose, decode

from tests.support.processes import ManagedProcess, unopush

pytestmark = pytest.mark.integration

CAM = SynthCamera()
# small steps (< 30 mm, < 20 degrees) so the sidecar's jump gate accepts every pose
TRUTH = [(0.0, 0.0, 0.0), (0.012, -0.008, 0.15), (0.025, -0.015, 0.3), (0.03, 0.005, 0.2), (0.015, 0.02, -0.1),
         (-0.005, 0.01, -0.25)]


class Collector:
    """Every sample on a key: (payload bytes, attachment bytes or None)."""

    def __init__(self, session: zenoh.Session, key: str):
        self.items: list[tuple[bytes, bytes | None]] = []
        self.cond = threading.Condition()
        self.sub = session.declare_subscriber(key, self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        att = None if sample.attachment is None else sample.attachment.to_bytes()
        with self.cond:
            self.items.append((sample.payload.to_bytes(), att))
            self.cond.notify_all()

    def wait(self, predicate, timeout_s: float) -> bool:
        with self.cond:
            return self.cond.wait_for(lambda: predicate(self.items), timeout_s)


def calibration_files(tmp_path) -> tuple[str, str]:
    write_intrinsics(tmp_path / "camera.yaml", Intrinsics(CAM.K, np.zeros(5), CAM.width, CAM.height, 0.1))
    write_table(tmp_path / "table.json", TableCalibration(CAM.table_from_camera, 0.0))
    return str(tmp_path / "camera.yaml"), str(tmp_path / "table.json")


def scene_folder(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    tex = apriltag_texture(0)
    for n, (x, y, yaw) in enumerate(TRUTH):
        img = render_tag(CAM, 0, 0.05, x, y, 0.03, yaw, texture=tex, rng=np.random.default_rng(n))
        cv2.imwrite(str(folder / f"frame{n:02d}.png"), img)
    return folder


def camera_process(endpoint: str, keys, *args: str) -> ManagedProcess:
    return unopush("camera", "-e", endpoint, "--prefix", keys.prefix, *args, name="unopush camera", ready_timeout_s=30)


def sidecar(endpoint: str, keys, tmp_path) -> ManagedProcess:
    tags = tags_file(tmp_path / "tags.json")
    return ManagedProcess([str(BINARY), "--connect", endpoint, "--prefix", keys.prefix, "--camera", "top",
                           "--tags", str(tags)], name="uno-perception", ready_timeout_s=30)


def pose_error(pose: ObjectPose, truth: tuple[float, float, float]) -> tuple[float, float]:
    x, y, yaw = truth
    return 1000 * math.hypot(pose.x - x, pose.y - y), math.degrees(abs(math.remainder(pose.theta - yaw, 2 * math.pi)))


@pytest.mark.skipif(not BINARY.exists(), reason=f"uno-perception not built at {BINARY} (make cpp)")
def test_folder_replay_gives_the_sidecar_the_rendered_poses(router_endpoint, session, keys, tmp_path):
    intrinsics, table = calibration_files(tmp_path)
    images = Collector(session, keys.camera_image("top"))
    infos = Collector(session, keys.camera_info("top"))
    poses = Collector(session, keys.object_pose)
    with sidecar(router_endpoint, keys, tmp_path) as perception, \
            camera_process(router_endpoint, keys, "--folder", str(scene_folder(tmp_path)), "--loop", "--rate-hz",
                           "15", "--intrinsics", intrinsics, "--table", table) as camera:
        seen = lambda items: {decode(ObjectPose, p).seq % len(TRUTH) for p, _ in items} >= set(range(len(TRUTH)))  # noqa: E731
        assert poses.wait(seen, 20), f"{camera.output()}\n{perception.output()}"
        assert infos.wait(lambda items: len(items) >= 1, 3)
        status = [decode(ComponentStatus, r.ok.payload.to_bytes())
                  for r in session.get(keys.status("camera"), timeout=2.0) if r.ok is not None]
        alive = [str(r.ok.key_expr) for r in session.liveliness().get(keys.alive("camera"), timeout=2.0) if r.ok]
        queried = [decode(CameraInfo, r.ok.payload.to_bytes())
                   for r in session.get(keys.camera_info("top"), timeout=2.0) if r.ok is not None]
        camera.signal(signal.SIGTERM)
        assert camera.proc.wait(10) == 0, camera.output()
    headers = {}
    for payload, attachment in list(images.items):
        h = decode(ImageHeader, attachment)
        assert (h.camera, h.width, h.height, h.encoding, h.step) == ("top", 640, 480, "mono8", 640)
        assert len(payload) == h.step * h.height and h.stamp_s <= h.publish_wall_s < h.stamp_s + 0.5
        assert abs(h.stamp_s - time.time()) < 60
        headers[h.seq] = h
    seqs = [decode(ImageHeader, a).seq for _, a in images.items]
    assert seqs == sorted(set(seqs)) and len(seqs) >= len(TRUTH), seqs  # DROP may lose a frame, never reorder
    for info in [decode(CameraInfo, p) for p, _ in infos.items] + queried:
        assert (info.camera, info.width, info.height) == ("top", 640, 480)
        assert (info.fx, info.fy, info.cx, info.cy) == (600.0, 600.0, 319.5, 239.5)
        assert np.allclose(info.table_from_camera, CAM.table_from_camera.ravel()) and info.distortion == [0.0] * 5
    errors, stamps_checked = [], 0
    for payload, _ in poses.items:
        pose = decode(ObjectPose, payload)
        if pose.seq in headers:  # DROP may lose a frame on our link that still reached the sidecar
            assert pose.stamp_s == headers[pose.seq].stamp_s  # the pose carries its frame's capture stamp
            stamps_checked += 1
        errors.append(pose_error(pose, TRUTH[pose.seq % len(TRUTH)]))
    assert stamps_checked >= len(TRUTH) - 1, (stamps_checked, sorted(headers))
    assert max(e[0] for e in errors) < 1.0 and max(e[1] for e in errors) < 0.5, errors
    assert len(status) == 1 and status[0].component == "camera" and status[0].state == "running"
    assert status[0].counters["frames"] >= 1 and status[0].detail["camera_info"] == "ok"
    assert alive == [keys.alive("camera")]


def test_video_replay_in_rgb8_ends_with_its_last_frame(router_endpoint, session, keys, tmp_path):
    intrinsics, table = calibration_files(tmp_path)
    video = tmp_path / "scene.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (640, 480))
    for n in range(5):
        writer.write(np.full((480, 640, 3), 30 * n, np.uint8))
    writer.release()
    images = Collector(session, keys.camera_image("top"))
    statuses = Collector(session, keys.status("camera"))
    camera = camera_process(router_endpoint, keys, "--video", str(video), "--encoding", "rgb8", "--intrinsics",
                            intrinsics, "--table", table)
    camera.start()
    try:
        assert camera.proc.wait(20) == 0, camera.output()
    finally:
        camera.stop()
    last = decode(ComponentStatus, statuses.items[-1][0])
    assert last.state == "ended" and last.counters["frames"] == 5, last
    # frames go with congestion control DROP (as the sim's): a fresh link may drop one, never reorder
    headers = [decode(ImageHeader, a) for _, a in images.items]
    seqs = [h.seq for h in headers]
    assert len(seqs) >= 3 and seqs == sorted(set(seqs)) and set(seqs) <= set(range(5)), seqs
    assert all(h.encoding == "rgb8" and h.step == 3 * 640 for h in headers)
    assert all(len(p) == 3 * 640 * 480 for p, _ in images.items)
    mean_gap = (headers[-1].stamp_s - headers[0].stamp_s) / (seqs[-1] - seqs[0])
    assert mean_gap > 0.035, (mean_gap, last.timing)  # paced at the file's 25 Hz (a loaded machine is slower)


def test_bad_configuration_exits_2(router_endpoint, keys, tmp_path):
    intrinsics, table = calibration_files(tmp_path)
    small = tmp_path / "small"
    small.mkdir()
    cv2.imwrite(str(small / "a.png"), np.zeros((48, 64), np.uint8))
    cases = [(["--folder", str(small), "--intrinsics", intrinsics, "--table", table], "64x48 px frames"),
             (["--folder", str(small), "--intrinsics", str(tmp_path / "none.yaml")], "not found"),
             (["--device", "/dev/video-missing", "--intrinsics", intrinsics], "cannot open camera device")]
    for args, message in cases:
        proc = camera_process(router_endpoint, keys, *args)
        with pytest.raises(RuntimeError, match=r"exited with 2 before READY(.|\n)*" + message):
            proc.start()
