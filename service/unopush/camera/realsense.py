"""An Intel RealSense colour stream through ``pyrealsense2`` (optional: ``pip install pyrealsense2``).

Not exercised by the test suite (no device, and the package is not installed in CI)."""

from __future__ import annotations

import time

from unopush.camera.frames import CaptureError, Frame
from unopush.errors import ConfigError

FRAME_TIMEOUT_MS = 2000
DEFAULT_WIDTH, DEFAULT_HEIGHT, DEFAULT_RATE_HZ = 640, 480, 30


def import_realsense():
    try:
        import pyrealsense2 as rs
    except ImportError as exc:
        raise ConfigError("--realsense needs the pyrealsense2 package (pip install pyrealsense2, or the "
                          "unopush [realsense] extra)") from exc
    return rs


class RealSenseSource:
    paced = False

    def __init__(self, serial: str = "", width: int | None = None, height: int | None = None,
                 rate_hz: float | None = None, exposure: float | None = None):
        self.serial = serial
        self.name = f"realsense:{serial or 'first'}"
        self.width, self.height = width or DEFAULT_WIDTH, height or DEFAULT_HEIGHT
        self._rate = int(rate_hz or DEFAULT_RATE_HZ)
        self.exposure = exposure
        self.pipeline = None
        self._rs = None

    @property
    def rate_hz(self) -> float | None:
        return float(self._rate)

    def open(self) -> None:
        rs = self._rs = import_realsense()
        config = rs.config()
        if self.serial:
            config.enable_device(self.serial)
        config.enable_stream(rs.stream.color, self.width, self.height, rs.format.rgb8, self._rate)
        self.pipeline = rs.pipeline()
        try:
            profile = self.pipeline.start(config)
        except RuntimeError as exc:
            raise ConfigError(f"cannot start RealSense {self.serial or '(first device)'}: {exc}") from exc
        if self.exposure is not None:
            sensor = profile.get_device().first_color_sensor()
            sensor.set_option(rs.option.enable_auto_exposure, 0)
            sensor.set_option(rs.option.exposure, float(self.exposure))

    def read(self) -> Frame:
        try:
            frames = self.pipeline.wait_for_frames(FRAME_TIMEOUT_MS)
        except RuntimeError as exc:
            raise CaptureError(f"RealSense gave no frame: {exc}") from exc
        color = frames.get_color_frame()
        if not color:
            raise CaptureError("RealSense frame set without a colour frame")
        import numpy as np

        # the device stamp is on the host clock only in the global time domain; else stamp on arrival
        domain = color.get_frame_timestamp_domain()
        stamp = color.get_timestamp() / 1000.0 if domain == self._rs.timestamp_domain.global_time else time.time()
        return Frame(np.asanyarray(color.get_data()).copy(), "rgb", stamp)

    def close(self) -> None:
        if self.pipeline is not None:
            try:
                self.pipeline.stop()
            except RuntimeError:  # never started
                pass
