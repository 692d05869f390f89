"""uno-perception (the C++ sidecar) against a real router: poses, garbage, camera info, signals.

Frames are synthetic: cv2 renders the tag36h11 tag under a known homography (see
unopush.bench.perception). Skipped only when the binary has not been built (make cpp)."""

from __future__ import annotations

import json
import math
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh
from unopush.bench.perception import BINARY, SynthCamera, apriltag_texture, image_header, render_tag, tags_file
from unopush.protocol import ComponentStatus, ObjectPose, decode

from tests.support.processes import REPO, ManagedProcess

pytestmark = pytest.mark.skipif(not BINARY.exists(), reason=f"uno-perception not built at {BINARY} (make cpp)")

CAM = SynthCamera()
TEX = apriltag_texture(0)


class Poses:
    """Collects ObjectPose messages."""

    def __init__(self, session: zenoh.Session, key: str):
        self.items: list[dict] = []
        self.cond = threading.Condition()
        self.sub = session.declare_subscriber(key, self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        msg = json.loads(sample.payload.to_bytes())
        with self.cond:
            self.items.append(msg)
            self.cond.notify_all()

    def wait_seq(self, seq: int, timeout: float = 3.0) -> dict | None:
        with self.cond:
            self.cond.wait_for(lambda: any(m["seq"] == seq for m in self.items), timeout)
            return next((m for m in self.items if m["seq"] == seq), None)


def start_sidecar(endpoint: str, keys, tmp_path: Path, *extra: str) -> ManagedProcess:
    tags = tags_file(tmp_path / "tags.json")
    return ManagedProcess([str(BINARY), "--connect", endpoint, "--prefix", keys.prefix, "--camera", "top",
                           "--tags", str(tags), *extra], name="uno-perception", ready_timeout_s=30)


def status(session: zenoh.Session, keys) -> dict:
    for r in session.get(keys.status("perception"), timeout=2.0):
        if r.ok is not None:
            payload = r.ok.payload.to_bytes()
            decode(ComponentStatus, payload)  # a valid ComponentStatus of protocol.py in every state
            return json.loads(payload)
    raise AssertionError("no status reply")


def frame_publisher(session: zenoh.Session, keys, timeout_s: float = 10.0) -> zenoh.Publisher:
    """A publisher of camera frames that blocks rather than drops, returned once the sidecar's
    subscriber matches it: a frame put before the route exists is lost (seen in a fresh-clone run)."""
    pub = session.declare_publisher(keys.camera_image("top"), congestion_control=zenoh.CongestionControl.BLOCK)
    deadline = time.monotonic() + timeout_s
    while not pub.matching_status.matching:
        assert time.monotonic() < deadline, "the sidecar's frame subscriber never matched"
        time.sleep(0.02)
    return pub


def put_frame(pub, seq: int, img: np.ndarray, encoding: str = "mono8") -> None:
    h, w = img.shape[:2]
    pub.put(img.tobytes(), attachment=json.dumps(image_header(seq, 10.0 + 0.05 * seq, w, h, encoding)).encode())


def frame(x: float, y: float, yaw: float, seed: int = 0) -> np.ndarray:
    return render_tag(CAM, 0, 0.05, x, y, 0.03, yaw, texture=TEX, rng=np.random.default_rng(seed))


def test_pose_matches_known_pose(router_endpoint, session, keys, tmp_path):
    poses = Poses(session, keys.object_pose)
    session.put(keys.camera_info("top"), json.dumps(CAM.info()))
    with start_sidecar(router_endpoint, keys, tmp_path) as proc:
        pub = frame_publisher(session, keys)
        truth = [(0.0, 0.0, 0.0), (0.05, -0.03, 1.0), (-0.07, 0.04, -2.5), (-0.06, 0.05, -2.45),
                 (-0.055, 0.055, -2.4)]
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and not poses.items:  # until the camera info has landed
            session.put(keys.camera_info("top"), json.dumps(CAM.info()))  # as the 1 Hz info would
            put_frame(pub, 0, frame(*truth[0]))
            time.sleep(0.1)
        errs = []
        for i, (x, y, th) in enumerate(truth, start=1):
            img = frame(x, y, th, seed=i)
            if i == 2:  # rgb8 works like mono8
                put_frame(pub, i, np.repeat(img[:, :, None], 3, axis=2), "rgb8")
            else:
                put_frame(pub, i, img)
            m = poses.wait_seq(i)
            assert m is not None, proc.output()
            decode(ObjectPose, m)  # what the service's subscriber accepts
            assert m["schema"] == 1 and m["source"] == "perception" and m["object"] == "X" and m["tag_id"] == 0
            assert m["stamp_s"] == pytest.approx(10.0 + 0.05 * i)
            assert all(math.isfinite(m[k]) for k in ("x", "y", "theta", "publish_wall_s"))
            errs.append((1000 * math.hypot(m["x"] - x, m["y"] - y),
                         math.degrees(abs(math.remainder(m["theta"] - th, 2 * math.pi))), m["quality"]))
        for pe, ye, _ in errs:
            assert pe < 0.5 and ye < 0.3, errs
        # seq 2 and 3 jump > 30 mm from the last accepted pose (seq 1): published with ok=false; seq 3, 4, 5
        # are mutually consistent, so the third of them becomes the new reference (the object moved)
        ok = [q["ok"] for _, _, q in errs]
        assert ok == [True, False, False, False, True], errs
        assert "jump" in errs[1][2]["reason"] and errs[0][2]["decision_margin"] > 30
        st = status(session, keys)
        assert st["component"] == "perception" and st["state"] == "running", json.dumps(st)
        assert st["counters"]["poses_out"] >= 2 and st["counters"]["rejected"] >= 1
        assert st["timing"]["detect_ms_p50"] > 0
        # liveliness token
        alive = [r.ok.key_expr for r in session.liveliness().get(keys.alive("perception"), timeout=2.0) if r.ok]
        assert [str(k) for k in alive] == [keys.alive("perception")]


def test_garbage_frames_are_counted_and_survived(router_endpoint, session, keys, tmp_path):
    poses = Poses(session, keys.object_pose)
    info = json.dumps(CAM.info()).encode()
    q = session.declare_queryable(keys.camera_info("top"), lambda query: query.reply(query.key_expr, info))
    with start_sidecar(router_endpoint, keys, tmp_path) as proc:
        pub = frame_publisher(session, keys)
        w, h = CAM.width, CAM.height
        good = frame(0.01, 0.02, 0.3)
        hdr = image_header(1, 1.0, w, h)
        bad = [
            (b"\x00" * 1000, json.dumps(hdr).encode()),                                  # wrong size
            (good.tobytes(), json.dumps({**hdr, "encoding": "bgr8"}).encode()),          # encoding
            (b"", json.dumps(hdr).encode()),                                             # empty
            (good.tobytes(), None),                                                      # no attachment
            (good.tobytes(), b"\xff\xfe not json"),                                      # bad header
            (good.tobytes(), json.dumps({**hdr, "schema": 7}).encode()),                 # schema
            (good.tobytes()[:-w], json.dumps({**hdr, "height": h}).encode()),            # short
        ]
        # one at a time: the sidecar keeps only the newest frame, so a burst on a loaded machine would
        # replace frames before they are looked at (dropped, not bad)
        for n, (payload, attachment) in enumerate(bad, start=1):
            if attachment is None:
                pub.put(payload)
            else:
                pub.put(payload, attachment=attachment)
            deadline = time.monotonic() + 10
            st = status(session, keys)
            while st["counters"]["bad_frames"] < n and time.monotonic() < deadline:
                time.sleep(0.05)
                st = status(session, keys)
        assert st["counters"]["bad_frames"] == 7, st
        assert st["counters"]["frames_in"] >= 7
        assert st["detail"]["last_bad_frame"], st
        assert proc.alive
        # still answers good frames
        m = None
        for seq in range(10, 40):
            put_frame(pub, seq, good)
            m = poses.wait_seq(seq, timeout=0.2)
            if m:
                break
        assert m is not None, proc.output()
        assert 1000 * math.hypot(m["x"] - 0.01, m["y"] - 0.02) < 0.5 and m["quality"]["ok"]
    q.undeclare()


def test_no_poses_without_camera_info(router_endpoint, session, keys, tmp_path):
    poses = Poses(session, keys.object_pose)
    with start_sidecar(router_endpoint, keys, tmp_path):
        pub = frame_publisher(session, keys)
        img = frame(0.0, 0.0, 0.0)
        for seq in range(10):
            put_frame(pub, seq, img)
            time.sleep(0.05)
        st = status(session, keys)
        assert st["state"] == "waiting_camera_info", st
        assert "camera info" in st["detail"]["reason"]
        # a bad camera info (non-positive focal length: raw JSON, the pydantic model would refuse it)
        session.put(keys.camera_info("top"), json.dumps(CAM.info(fx=0.0)))
        time.sleep(0.3)
        for seq in range(10, 15):
            put_frame(pub, seq, img)
            time.sleep(0.05)
        st = status(session, keys)
        assert st["state"] == "waiting_camera_info" and "focal" in st["detail"]["reason"], st
        # camera info of the wrong size for the frames
        session.put(keys.camera_info("top"), json.dumps(CAM.info(width=320, height=240)))
        time.sleep(0.3)
        for seq in range(15, 20):
            put_frame(pub, seq, img)
            time.sleep(0.05)
        st = status(session, keys)
        assert st["state"] == "camera_info_mismatch" and "320x240" in st["detail"]["reason"], st
        assert st["counters"]["frames_processed"] >= 5
        assert poses.items == []
        # heartbeat on the status key at 1 Hz
        beats = []
        sub = session.declare_subscriber(keys.status("perception"), lambda s: beats.append(s))
        time.sleep(1.3)
        sub.undeclare()
        assert beats


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_exits_zero(router_endpoint, keys, tmp_path, sig):
    proc = start_sidecar(router_endpoint, keys, tmp_path).start()
    try:
        t0 = time.monotonic()
        proc.signal(sig)
        proc.proc.wait(10)
        assert proc.proc.returncode == 0, proc.output()
        assert time.monotonic() - t0 < 5
    finally:
        proc.stop()


def test_bad_arguments_and_missing_tags_file(tmp_path):
    import subprocess

    r = subprocess.run([str(BINARY), "--tags", str(tmp_path / "missing.json")], capture_output=True, text=True,
                       timeout=10, cwd=REPO)
    assert r.returncode == 2 and "missing.json" in r.stderr
    r = subprocess.run([str(BINARY), "--decimate", "zero"], capture_output=True, text=True, timeout=10, cwd=REPO)
    assert r.returncode == 2


def test_offline_bench_json(tmp_path):
    import subprocess

    tags = tags_file(tmp_path / "tags.json")
    r = subprocess.run([str(BINARY), "--tags", str(tags), "--bench", "40"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["width"] == 640 and out["height"] == 480 and out["missed"] == 0
    assert out["position_error_mm_p50"] < 0.3 and out["detect_ms_p50"] > 0
