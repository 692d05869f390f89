"""`unopush bench perception [--json] [--frames N] [--rate HZ] [-- SIDECAR ARGS]`: frame-to-pose latency.

Starts a Zenoh router in this process, the C++ sidecar ``build/perception_cpp/uno-perception`` as a
child, publishes synthetic 640x480 mono8 frames of an AprilTag (tag36h11, rendered with cv2 under a
known homography) at about 25 Hz and measures, per frame, the time from its publish (``time.time()``
just before ``put``) to the arrival of its pose at a Python subscriber (matched by ``seq``). The
detection time comes from the sidecar's status (``timing.detect_ms_p50/p99``). The last stdout line
is one JSON object ``{"bench": "perception", ...}``.

The renderer here is also what the pytest suite of the sidecar uses (``tests/perception``).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import zenoh

REPO = Path(__file__).resolve().parents[3]
BINARY = Path(os.environ.get("UNOPUSH_PERCEPTION_BIN", REPO / "build" / "perception_cpp" / "uno-perception"))

# ---------------------------------------------------------------------------------------------
# synthetic camera and frames


@dataclass
class SynthCamera:
    width: int = 640
    height: int = 480
    f: float = 600.0
    height_m: float = 0.7
    tilt_x: float = 0.05
    tilt_y: float = -0.03

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.f, 0, (self.width - 1) / 2], [0, self.f, (self.height - 1) / 2], [0, 0, 1.0]])

    @property
    def table_from_camera(self) -> np.ndarray:
        """Camera above the table origin looking down (image x ~ table +x, image y ~ table -y), tilted."""
        a, b = self.tilt_x, self.tilt_y
        rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
        ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
        T = np.eye(4)
        T[:3, :3] = rx @ ry @ np.diag([1.0, -1.0, -1.0])
        T[2, 3] = self.height_m
        return T

    def info(self, camera: str = "top", **override) -> dict:
        K = self.K
        msg = {"schema": 1, "camera": camera, "width": self.width, "height": self.height, "fx": K[0, 0],
               "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2], "distortion": [],
               "table_from_camera": [float(v) for v in self.table_from_camera.ravel()], "table_height_m": 0.0}
        msg.update(override)
        return msg


def apriltag_texture(tag_id: int, cell_px: int = 32) -> np.ndarray:
    """The printed tag36h11 tag with its one-cell white border (10 x 10 cells), row 0 = top.

    cv2.aruco's DICT_APRILTAG_36h11 marker is the AprilTag rotated by 180 degrees (same id)."""
    import cv2

    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    marker = cv2.aruco.generateImageMarker(d, tag_id, 8 * cell_px, borderBits=1)
    marker = cv2.rotate(marker, cv2.ROTATE_180)
    return cv2.copyMakeBorder(marker, cell_px, cell_px, cell_px, cell_px, cv2.BORDER_CONSTANT, value=255)


def render_tag(cam: SynthCamera, tag_id: int, size_m: float, x: float, y: float, z: float, yaw: float, *,
               background: int = 150, supersample: int = 4, noise: float = 1.0,
               rng: np.random.Generator | None = None, texture: np.ndarray | None = None) -> np.ndarray:
    """mono8 image of one tag facing up at (x, y, z) with its +x axis at yaw (table frame).

    Exact homography texture -> image, rendered at `supersample` x the resolution (pixel centres
    mapped exactly) and area-averaged down."""
    import cv2

    tex = apriltag_texture(tag_id) if texture is None else texture
    S = tex.shape[0]
    cell = size_m / 8.0
    s = 10.0 * cell / S  # metres per texel
    # texel centre (i + 0.5) -> tag coords u = (i + 0.5) * s - 5 cell
    A = np.array([[s, 0, 0.5 * s - 5 * cell], [0, s, 0.5 * s - 5 * cell], [0, 0, 1.0]])
    T = cam.table_from_camera
    R_ct = T[:3, :3].T
    t_ct = -R_ct @ T[:3, 3]
    xa = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    ya = np.array([np.sin(yaw), -np.cos(yaw), 0.0])  # +y of the print (down) on the table
    C = np.array([x, y, z])
    H_uv = cam.K @ np.column_stack([R_ct @ xa, R_ct @ ya, R_ct @ C + t_ct])
    F = supersample
    S_F = np.array([[F, 0, (F - 1) / 2], [0, F, (F - 1) / 2], [0, 0, 1.0]])
    H = S_F @ H_uv @ A
    hi = cv2.warpPerspective(tex, H, (cam.width * F, cam.height * F), flags=cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_CONSTANT, borderValue=background)
    img = cv2.resize(hi, (cam.width, cam.height), interpolation=cv2.INTER_AREA).astype(np.float32)
    if noise > 0:
        img += (rng or np.random.default_rng(0)).normal(0, noise, img.shape).astype(np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def image_header(seq: int, stamp_s: float, width: int, height: int, encoding: str = "mono8",
                 camera: str = "top", step: int | None = None) -> dict:
    ch = 3 if encoding == "rgb8" else 1
    return {"schema": 1, "camera": camera, "seq": seq, "stamp_s": stamp_s, "publish_wall_s": time.time(),
            "width": width, "height": height, "encoding": encoding, "step": step or width * ch}


def tags_file(path: Path, tag_id: int = 0, object_name: str = "X", size_m: float = 0.05,
              height_m: float = 0.03) -> Path:
    path.write_text(json.dumps({"schema": 1, "family": "tag36h11", "tags": [
        {"id": tag_id, "object": object_name, "size_m": size_m, "height_m": height_m, "offset_xy_m": [0, 0],
         "yaw_rad": 0}]}))
    return path


# ---------------------------------------------------------------------------------------------
# the bench


def _pct(v: list[float], q: float) -> float:
    return round(float(np.percentile(np.asarray(v), q)), 3) if v else float("nan")


@dataclass
class _BenchArgs:
    as_json: bool
    n_frames: int
    rate_hz: float
    sidecar_args: list[str]  # everything after "--"


def _parse_args(argv: list[str]) -> _BenchArgs:
    extra = argv[argv.index("--") + 1:] if "--" in argv else []  # passed on to the sidecar
    argv = argv[:argv.index("--")] if "--" in argv else argv
    return _BenchArgs(as_json="--json" in argv,
                     n_frames=int(argv[argv.index("--frames") + 1]) if "--frames" in argv else 300,
                     rate_hz=float(argv[argv.index("--rate") + 1]) if "--rate" in argv else 25.0,
                     sidecar_args=extra)


def _prerender(cam: SynthCamera) -> tuple[list[bytes], list[tuple[float, float, float]]]:
    """60 frames of the tag moving on an ellipse and their true poses; pre-rendered so rendering is not timed."""
    tex = apriltag_texture(0)
    rng = np.random.default_rng(1)
    frames, truth = [], []
    for k in range(60):
        a = 2 * np.pi * k / 60
        x, y, th = 0.08 * np.cos(a), 0.06 * np.sin(a), float(np.arctan2(np.sin(a + 0.3), np.cos(a + 0.3)))
        frames.append(render_tag(cam, 0, 0.05, x, y, 0.03, th, texture=tex, rng=rng).tobytes())
        truth.append((x, y, th))
    return frames, truth


class _PoseCollector:
    """Arrival time (time.time()) and message of every ObjectPose, by seq."""

    def __init__(self) -> None:
        self.arrivals: dict[int, tuple[float, dict]] = {}
        self.cond = threading.Condition()

    def on_pose(self, sample: zenoh.Sample) -> None:
        t = time.time()
        msg = json.loads(sample.payload.to_bytes())
        with self.cond:
            self.arrivals[int(msg["seq"])] = (t, msg)
            self.cond.notify_all()

    def wait_for(self, seq: int, timeout: float) -> None:
        with self.cond:
            self.cond.wait_for(lambda: seq in self.arrivals, timeout=timeout)


def _start_sidecar(endpoint: str, prefix: str, tags: Path, extra: list[str]) -> subprocess.Popen:
    return subprocess.Popen([str(BINARY), "--connect", endpoint, "--prefix", prefix, "--camera", "top",
                             "--tags", str(tags), *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)


def _wait_ready(proc: subprocess.Popen, timeout_s: float = 30) -> bool:
    """Wait for the READY line (or EOF, or the timeout); then drain stdout. False when the sidecar exited."""
    deadline = time.monotonic() + timeout_s
    assert proc.stdout is not None
    while True:
        line = proc.stdout.readline()
        if line.startswith("READY") or not line or time.monotonic() > deadline:
            break
    if proc.poll() is not None:
        return False
    threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()  # drain
    return True


def _stop_sidecar(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)


def _publish_frames(pub, cam: SynthCamera, frames: list[bytes], count: int, rate_hz: float) -> dict[int, float]:
    """Publish `count` frames at `rate_hz`; the wall time of each publish by seq."""
    sent: dict[int, float] = {}
    period = 1.0 / rate_hz
    t_next = time.monotonic()
    for i in range(count):
        hdr = image_header(i, 0.04 * i, cam.width, cam.height)
        t_pub = time.time()
        hdr["publish_wall_s"] = t_pub
        pub.put(frames[i % len(frames)], attachment=json.dumps(hdr).encode())
        sent[i] = t_pub
        t_next += period
        time.sleep(max(0.0, t_next - time.monotonic()))
    return sent


def _query_status(session, keys) -> dict:
    status = {}
    for r in session.get(keys.status("perception"), timeout=2.0):
        if r.ok is not None:
            status = json.loads(r.ok.payload.to_bytes())
    return status


def _summary(args: _BenchArgs, cam: SynthCamera, truth: list[tuple[float, float, float]], sent: dict[int, float],
            arrivals: dict[int, tuple[float, dict]], warmup: int, status: dict) -> dict:
    lat, err_mm = [], []
    for i in range(warmup, args.n_frames + warmup):
        if i in arrivals:
            t, msg = arrivals[i]
            lat.append(1000 * (t - sent[i]))
            x, y, _ = truth[i % len(truth)]
            err_mm.append(1000 * float(np.hypot(msg["x"] - x, msg["y"] - y)))
    timing = status.get("timing", {})
    return {"bench": "perception", "detect_ms_p50": round(timing.get("detect_ms_p50", float("nan")), 3),
            "detect_ms_p99": round(timing.get("detect_ms_p99", float("nan")), 3),
            "frame_to_pose_ms_p50": _pct(lat, 50), "frame_to_pose_ms_p99": _pct(lat, 99),
            "width": cam.width, "height": cam.height, "frames": args.n_frames, "poses": len(lat),
            "rate_hz": args.rate_hz, "position_error_mm_p50": _pct(err_mm, 50),
            "frames_dropped": status.get("counters", {}).get("frames_dropped"), "sidecar_args": args.sidecar_args}


def main(argv: list[str]) -> int:
    from unopush.protocol import Keys
    from unopush.transport.session import ZenohConfig, free_tcp_port, open_router, open_session

    args = _parse_args(argv)
    if not BINARY.exists():
        print(f"uno-perception not built at {BINARY} (make cpp)", file=sys.stderr)
        return 1
    cam = SynthCamera()
    frames, truth = _prerender(cam)

    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    keys = Keys(f"uno/bench{os.getpid()}")
    router = open_router(endpoint)
    session = open_session(ZenohConfig(connect=endpoint))
    tmp = tempfile.TemporaryDirectory()
    tags = tags_file(Path(tmp.name) / "tags.json")
    proc = None
    try:
        info = json.dumps(cam.info()).encode()
        info_q = session.declare_queryable(keys.camera_info("top"), lambda q: q.reply(q.key_expr, info))
        poses = _PoseCollector()
        pose_sub = session.declare_subscriber(keys.object_pose, poses.on_pose)
        proc = _start_sidecar(endpoint, keys.prefix, tags, args.sidecar_args)
        if not _wait_ready(proc):
            print(f"uno-perception exited early ({proc.returncode})", file=sys.stderr)
            return 1
        pub = session.declare_publisher(keys.camera_image("top"))
        warmup = 20
        sent = _publish_frames(pub, cam, frames, args.n_frames + warmup, args.rate_hz)
        poses.wait_for(args.n_frames + warmup - 1, timeout=2.0)
        out = _summary(args, cam, truth, sent, poses.arrivals, warmup, _query_status(session, keys))
        if not args.as_json:
            print(f"perception: {out['poses']}/{args.n_frames} poses, frame->pose p50 {out['frame_to_pose_ms_p50']} ms "
                  f"p99 {out['frame_to_pose_ms_p99']} ms, detect p50 {out['detect_ms_p50']} ms")
        print(json.dumps(out))
        pose_sub.undeclare()
        info_q.undeclare()
        pub.undeclare()
        return 0
    finally:
        if proc is not None:
            _stop_sidecar(proc)
        session.close()
        router.close()
        tmp.cleanup()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
