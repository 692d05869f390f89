"""uno-perception on the real PyBullet camera: for every built-in object at several poses the
published pose matches the simulator's ground truth, and OpenCV's own AprilTag detector
(cv2.aruco DICT_APRILTAG_36h11) on the same frames agrees within its lower precision."""

from __future__ import annotations

import json
import math
import threading
import time

import cv2
import numpy as np
import pytest
import zenoh
from unopush.bench.perception import BINARY
from unopush.protocol import CameraInfo, ClockAck, ImageHeader, decode

from tests.support.processes import REPO, ManagedProcess, unopush

pytestmark = [pytest.mark.integration,
              pytest.mark.skipif(not BINARY.exists(), reason=f"uno-perception not built at {BINARY} (make cpp)")]

POS_MEDIAN_TOL_M = 0.0005
YAW_MEDIAN_TOL_RAD = math.radians(0.3)
POS_MAX_TOL_M = 0.0015
YAW_MAX_TOL_RAD = math.radians(1.0)
ARUCO_POS_TOL_M = 0.004      # cv2.aruco corners are several times less precise
ARUCO_YAW_TOL_RAD = math.radians(3.0)
POSES = [(-0.05, 0.0, 0.3), (0.06, -0.12, 1.9), (-0.14, 0.15, -2.4)]
OBJECTS = ["X", "A", "B", "C", "D"]
POSES_PER_PLACEMENT = 3


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class Recorder:
    """Acks every lockstep tick (the sim then runs freely) and keeps poses, truths and frames by stamp."""

    def __init__(self, session: zenoh.Session, keys):
        self.lock = threading.Lock()
        self.poses: dict[float, dict] = {}
        self.truths: dict[float, dict] = {}
        self.frames: dict[float, np.ndarray] = {}
        self.info: CameraInfo | None = None
        k = keys
        self.subs = [
            session.declare_subscriber(k.object_pose, self._pose),
            session.declare_subscriber(k.sim_truth, self._truth),
            session.declare_subscriber(k.camera_image("top"), self._frame),
            session.declare_subscriber(k.camera_info("top"), self._info),
            session.declare_subscriber(k.clock, lambda s: session.put(
                k.clock_ack, ClockAck(tick=json.loads(s.payload.to_bytes())["tick"], client_id="test").to_bytes())),
        ]

    def _pose(self, s):
        m = json.loads(s.payload.to_bytes())
        with self.lock:
            self.poses[round(m["stamp_s"], 6)] = m

    def _truth(self, s):
        m = json.loads(s.payload.to_bytes())
        with self.lock:
            self.truths[round(m["stamp_s"], 6)] = m

    def _frame(self, s):
        h = decode(ImageHeader, s.attachment.to_bytes())
        img = np.frombuffer(s.payload.to_bytes(), np.uint8).reshape(h.height, h.step)[:, :h.width]
        with self.lock:
            self.frames[round(h.stamp_s, 6)] = img.copy()

    def _info(self, s):
        self.info = decode(CameraInfo, s.payload.to_bytes())

    def clear(self):
        with self.lock:
            self.poses.clear()
            self.truths.clear()
            self.frames.clear()

    def matched(self, n: int, timeout_s: float) -> list[tuple[dict, dict, np.ndarray | None]]:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                stamps = sorted(t for t, p in self.poses.items() if p["quality"]["ok"] and t in self.truths)
                if len(stamps) >= n:
                    return [(self.poses[t], self.truths[t], self.frames.get(t)) for t in stamps[-n:]]
            time.sleep(0.05)
        raise AssertionError(f"fewer than {n} accepted poses matched to the truth in {timeout_s} s")


def aruco_planar_pose(img: np.ndarray, info: CameraInfo, plane_z: float) -> tuple[float, float, float] | None:
    """Pose of the tag from cv2.aruco corners: ray through the centre ∩ tag plane, yaw from the x edge.
    OpenCV's marker is the AprilTag rotated 180°: its corners 0..3 are (+h,+h), (−h,+h), (−h,−h), (+h,−h)."""
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11),
                                       cv2.aruco.DetectorParameters())
    corners, ids, _ = detector.detectMarkers(img)
    if ids is None or len(ids) == 0:
        return None
    c = corners[0].reshape(4, 2)
    T = np.array(info.table_from_camera).reshape(4, 4)
    K_inv = np.linalg.inv(np.array([[info.fx, 0, info.cx], [0, info.fy, info.cy], [0, 0, 1]]))

    def on_plane(px):
        ray = T[:3, :3] @ (K_inv @ np.array([px[0], px[1], 1.0]))
        origin = T[:3, 3]
        t = (plane_z - origin[2]) / ray[2]
        return origin + t * ray

    pts = np.array([on_plane(p) for p in c])
    centre = pts.mean(0)
    x_axis = (pts[0] + pts[3]) / 2 - (pts[1] + pts[2]) / 2   # +x edge midpoint minus −x edge midpoint
    return float(centre[0]), float(centre[1]), math.atan2(x_axis[1], x_axis[0])


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    from unopush.protocol import Keys
    from unopush.transport.session import ZenohConfig, free_tcp_port, open_router, open_session

    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    keys = Keys("uno/acc")
    router = open_router(endpoint)
    common = ["--connect", endpoint, "--prefix", keys.prefix]
    sim = unopush("sim", *common, "--lockstep", "--object", "X", name="sim").start()
    sidecar = ManagedProcess([str(BINARY), *common, "--tags", str(REPO / "deploy" / "tags.json")],
                             name="uno-perception", ready_timeout_s=30).start()
    session = open_session(ZenohConfig(connect=endpoint))
    rec = Recorder(session, keys)
    yield session, keys, rec
    session.close()
    sidecar.stop()
    sim.stop()
    router.close()


def reset(session, keys, obj: str, pose) -> None:
    req = json.dumps({"schema": 1, "object": obj, "pose": list(pose)}).encode()
    replies = [json.loads(r.ok.payload.to_bytes()) for r in session.get(keys.sim_reset, payload=req, timeout=10)
               if r.ok is not None]
    assert replies and replies[0]["ok"], replies


@pytest.mark.parametrize("obj", OBJECTS)
def test_perception_matches_truth_and_aruco(rig, obj):
    session, keys, rec = rig
    tags = {t["object"]: t for t in json.loads((REPO / "deploy" / "tags.json").read_text())["tags"]}
    pos_err, yaw_err, aruco_pos, aruco_yaw = [], [], [], []
    for pose in POSES:
        reset(session, keys, obj, pose)
        time.sleep(0.2)
        rec.clear()
        for p, t, frame in rec.matched(POSES_PER_PLACEMENT, timeout_s=30):
            assert p["object"] == obj and p["source"] == "perception"
            pos_err.append(math.hypot(p["x"] - t["x"], p["y"] - t["y"]))
            yaw_err.append(abs(wrap(p["theta"] - t["theta"])))
            if frame is not None and rec.info is not None:
                a = aruco_planar_pose(frame, rec.info, tags[obj]["height_m"])
                assert a is not None, "cv2.aruco found no tag in the frame"
                aruco_pos.append(math.hypot(a[0] - p["x"], a[1] - p["y"]))
                aruco_yaw.append(abs(wrap(a[2] - p["theta"])))
    print(f"ACCURACY {obj}: position median {np.median(pos_err) * 1e3:.3f} max {max(pos_err) * 1e3:.3f} mm, "
          f"yaw median {math.degrees(np.median(yaw_err)):.3f} max {math.degrees(max(yaw_err)):.3f} deg, "
          f"aruco vs sidecar max {max(aruco_pos or [0]) * 1e3:.2f} mm / {math.degrees(max(aruco_yaw or [0])):.2f} deg")
    assert np.median(pos_err) <= POS_MEDIAN_TOL_M and max(pos_err) <= POS_MAX_TOL_M, pos_err
    assert np.median(yaw_err) <= YAW_MEDIAN_TOL_RAD and max(yaw_err) <= YAW_MAX_TOL_RAD, yaw_err
    assert aruco_pos, "no frame matched a pose for the cv2.aruco cross-check"
    assert max(aruco_pos) <= ARUCO_POS_TOL_M and max(aruco_yaw) <= ARUCO_YAW_TOL_RAD, (aruco_pos, aruco_yaw)
