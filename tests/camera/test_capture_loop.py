"""The camera endpoint in-process with a scripted source: a failing capture is counted and retried,
a live source is not paced, and a frame of the wrong size is dropped."""

from __future__ import annotations

import threading
import time

import numpy as np
from unopush.camera.endpoint import CameraEndpoint, CameraSettings
from unopush.camera.frames import CaptureError, Frame
from unopush.protocol import CameraInfo, ImageHeader, decode


class ScriptedSource:
    """A live source: frames of 8x6 px, a failure as the 3rd read, a 4x4 frame as the 5th."""

    name = "scripted"
    paced = False
    rate_hz = None

    def __init__(self) -> None:
        self.reads = 0
        self.closed = False

    def open(self) -> None:
        pass

    def read(self) -> Frame:
        self.reads += 1
        if self.reads == 3:
            raise CaptureError("cable pulled")
        time.sleep(0.01)
        size = (4, 4) if self.reads == 5 else (6, 8)
        return Frame(np.full(size, self.reads, np.uint8), "gray", time.time())

    def close(self) -> None:
        self.closed = True


def info() -> CameraInfo:
    return CameraInfo(camera="top", width=8, height=6, fx=10.0, fy=10.0, cx=3.5, cy=2.5,
                      table_from_camera=np.eye(4).ravel().tolist())


def test_failures_are_retried_and_wrong_sizes_dropped(zenoh_config, session, keys):
    got: list[ImageHeader] = []
    lock = threading.Lock()

    def on_image(sample) -> None:
        with lock:
            got.append(decode(ImageHeader, sample.attachment.to_bytes()))

    sub = session.declare_subscriber(keys.camera_image("top"), on_image)
    source = ScriptedSource()
    endpoint = CameraEndpoint(CameraSettings(prefix=keys.prefix), source, zenoh_config, info())
    endpoint.start()
    try:
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and (len(got) < 5 or endpoint.state != "running"):
            time.sleep(0.05)
        status = endpoint.status()
    finally:
        endpoint.stop()
        sub.undeclare()
    assert source.closed
    assert status.counters["capture_errors"] == 1 and status.counters["size_mismatch"] == 1, status
    assert status.state == "running" and status.counters["frames"] >= 5
    seqs = [h.seq for h in got]  # a live source does not wait for subscribers: the very first may be missed
    assert seqs == sorted(set(seqs)) and all((h.width, h.height) == (8, 6) for h in got)
