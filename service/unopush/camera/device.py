"""A V4L2/UVC camera through OpenCV's ``VideoCapture`` (the V4L2 backend on Linux)."""

from __future__ import annotations

import logging
import sys
import time

from unopush.camera.frames import CaptureError, Frame
from unopush.errors import ConfigError

log = logging.getLogger(__name__)
# V4L2's auto-exposure menu as OpenCV passes it through: 1 manual, 3 aperture priority (auto)
V4L2_MANUAL_EXPOSURE, V4L2_AUTO_EXPOSURE = 1, 3


class DeviceSource:
    paced = False

    def __init__(self, device: str, width: int | None = None, height: int | None = None,
                 rate_hz: float | None = None, exposure: float | None = None):
        self.device = int(device) if device.isdigit() else device
        self.name = f"v4l2:{device}"
        self.width, self.height, self.requested_rate_hz, self.exposure = width, height, rate_hz, exposure
        self.cap = None
        self.applied: dict[str, float] = {}  # what the driver reports after the settings

    @property
    def rate_hz(self) -> float | None:
        return self.applied.get("fps") or None

    def open(self) -> None:
        import cv2

        backend = cv2.CAP_V4L2 if sys.platform.startswith("linux") else cv2.CAP_ANY
        self.cap = cv2.VideoCapture(self.device, backend)
        if not self.cap.isOpened():
            raise ConfigError(f"cannot open camera device {self.device!r}")
        self.cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # the newest frame, not a queue of old ones
        self._set("width", cv2.CAP_PROP_FRAME_WIDTH, self.width)
        self._set("height", cv2.CAP_PROP_FRAME_HEIGHT, self.height)
        self._set("fps", cv2.CAP_PROP_FPS, self.requested_rate_hz)
        if self.exposure is not None:
            self._set("auto_exposure", cv2.CAP_PROP_AUTO_EXPOSURE, V4L2_MANUAL_EXPOSURE)
            self._set("exposure", cv2.CAP_PROP_EXPOSURE, self.exposure)
        for key, prop in (("width", cv2.CAP_PROP_FRAME_WIDTH), ("height", cv2.CAP_PROP_FRAME_HEIGHT),
                          ("fps", cv2.CAP_PROP_FPS), ("exposure", cv2.CAP_PROP_EXPOSURE)):
            self.applied[key] = float(self.cap.get(prop))

    def _set(self, what: str, prop: int, value: float | None) -> None:
        if value is not None and not self.cap.set(prop, float(value)):
            log.warning("camera %s: the driver refused %s = %s", self.device, what, value)

    def read(self) -> Frame:
        if not self.cap.grab():
            raise CaptureError(f"camera {self.device!r} gave no frame")
        stamp = time.time()  # grab() returns when the frame is in; retrieve() only decodes it
        ok, img = self.cap.retrieve()
        if not ok or img is None:
            raise CaptureError(f"camera {self.device!r}: a frame could not be decoded")
        return Frame(img, "gray" if img.ndim == 2 else "bgr", stamp)

    def close(self) -> None:
        if self.cap is not None:
            self.cap.release()
