"""One captured frame and the small interface every frame source implements."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

Color = Literal["gray", "bgr", "rgb"]
Encoding = Literal["mono8", "rgb8"]


@dataclass(frozen=True)
class Frame:
    pixels: np.ndarray   # HxW (gray) or HxWx3 uint8
    color: Color         # channel order of ``pixels``
    stamp_s: float       # time.time() at capture (as close to the exposure as the source allows)

    @property
    def width(self) -> int:
        return int(self.pixels.shape[1])

    @property
    def height(self) -> int:
        return int(self.pixels.shape[0])


class FrameSource(Protocol):
    """Opened by ``open()``, read frame by frame from one thread, closed once."""

    name: str            # for status and logs, e.g. "v4l2:/dev/video0"
    paced: bool          # True: frames come as fast as read (files), the endpoint paces them

    @property
    def rate_hz(self) -> float | None:
        """The source's own frame rate (a video's or a device's), if it has one."""

    def open(self) -> None: ...

    def read(self) -> Frame | None:
        """The next frame; None at the end of a replay. Raises CaptureError when a device fails."""

    def close(self) -> None: ...


class CaptureError(RuntimeError):
    """A device gave no frame (unplugged, timed out); the endpoint counts it and tries again."""


def to_encoding(frame: Frame, encoding: Encoding) -> np.ndarray:
    """The frame's pixels as a C-contiguous mono8 (HxW) or rgb8 (HxWx3) array."""
    import cv2

    px = frame.pixels
    if encoding == "mono8":
        if frame.color != "gray":
            px = cv2.cvtColor(px, cv2.COLOR_BGR2GRAY if frame.color == "bgr" else cv2.COLOR_RGB2GRAY)
    elif frame.color == "gray":
        px = cv2.cvtColor(px, cv2.COLOR_GRAY2RGB)
    elif frame.color == "bgr":
        px = cv2.cvtColor(px, cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(px, dtype=np.uint8)
