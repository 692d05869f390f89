"""``unopush calibrate capture``: save frames of a running camera endpoint as PNG files, the input of
``calibrate intrinsics`` and ``calibrate table``. Reads ``camera/<cam>/image`` like the sidecar does,
so it works with every camera endpoint (device, RealSense, replay, the sim)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import zenoh

from unopush.errors import ConfigError, ProtocolError
from unopush.protocol import ImageHeader, Keys, decode
from unopush.transport.session import ZenohConfig, open_session


def frame_pixels(header: ImageHeader, payload: bytes) -> np.ndarray:
    """The pixels of a frame as HxW (mono8) or HxWx3 BGR (rgb8, for cv2.imwrite)."""
    channels = 3 if header.encoding == "rgb8" else 1
    if len(payload) != header.step * header.height or header.step < header.width * channels:
        raise ProtocolError("frame payload does not match its header")
    rows = np.frombuffer(payload, np.uint8).reshape(header.height, header.step)[:, :header.width * channels]
    return rows.reshape(header.height, header.width) if channels == 1 else rows.reshape(
        header.height, header.width, 3)[:, :, ::-1]


def capture(zenoh_config: ZenohConfig, prefix: str, camera: str, out: Path, count: int, every_s: float,
            timeout_s: float) -> list[Path]:
    """Save ``count`` frames at least ``every_s`` apart into ``out``; ConfigError if none come in time."""
    import cv2

    out.mkdir(parents=True, exist_ok=True)
    saved: list[Path] = []
    done = threading.Event()
    last = [-float("inf")]

    def on_frame(sample: zenoh.Sample) -> None:
        now = time.monotonic()
        if done.is_set() or now - last[0] < every_s or sample.attachment is None:
            return
        try:
            header = decode(ImageHeader, sample.attachment.to_bytes())
            pixels = frame_pixels(header, sample.payload.to_bytes())
        except ProtocolError:
            return
        last[0] = now
        path = out / f"{camera}_{header.seq:06d}.png"
        cv2.imwrite(str(path), pixels)
        saved.append(path)
        print(f"saved {path}", flush=True)
        if len(saved) >= count:
            done.set()

    session = open_session(zenoh_config)
    try:
        sub = session.declare_subscriber(Keys(prefix).camera_image(camera), on_frame)
        done.wait(timeout_s)
        sub.undeclare()
    finally:
        session.close()
    if len(saved) < count:
        raise ConfigError(f"{len(saved)} of {count} frames of camera {camera!r} arrived within {timeout_s:g} s")
    return saved
