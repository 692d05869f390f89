"""Replays for tests and offline runs: a video file or a folder of images, optionally looped.

Frames are stamped when read (the capture time of a replay is its playback time); the endpoint paces
them at the file's rate or a chosen one (the camera contract has no acknowledgements to pace by)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from unopush.camera.frames import Frame
from unopush.errors import ConfigError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")


class VideoFileSource:
    paced = True

    def __init__(self, path: str | Path, loop: bool = False):
        self.path, self.loop = Path(path), loop
        self.name = f"video:{self.path}"
        self.cap = None
        self._fps = 0.0

    @property
    def rate_hz(self) -> float | None:
        return self._fps or None

    def open(self) -> None:
        import cv2

        if not self.path.is_file():
            raise ConfigError(f"video file {self.path} not found")
        self.cap = cv2.VideoCapture(str(self.path))
        if not self.cap.isOpened():
            raise ConfigError(f"cannot open video file {self.path}")
        fps = float(self.cap.get(cv2.CAP_PROP_FPS))
        self._fps = fps if np.isfinite(fps) and fps > 0 else 0.0

    def read(self) -> Frame | None:
        import cv2

        ok, img = self.cap.read()
        if not ok and self.loop:
            self.cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok, img = self.cap.read()
        if not ok:
            return None
        return Frame(img, "gray" if img.ndim == 2 else "bgr", time.time())

    def close(self) -> None:
        if self.cap is not None:
            self.cap.release()


class ImageFolderSource:
    """The images of a folder in name order (frame ``seq`` n is image ``n mod count``)."""

    paced = True

    def __init__(self, path: str | Path, loop: bool = False):
        self.path, self.loop = Path(path), loop
        self.name = f"folder:{self.path}"
        self.files: list[Path] = []
        self._next = 0

    @property
    def rate_hz(self) -> float | None:
        return None

    def open(self) -> None:
        if not self.path.is_dir():
            raise ConfigError(f"image folder {self.path} not found")
        self.files = sorted(f for f in self.path.iterdir() if f.suffix.lower() in IMAGE_SUFFIXES)
        if not self.files:
            raise ConfigError(f"no images ({', '.join(IMAGE_SUFFIXES)}) in {self.path}")

    def read(self) -> Frame | None:
        import cv2

        if self._next >= len(self.files):
            if not self.loop:
                return None
            self._next = 0
        path = self.files[self._next]
        self._next += 1
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None or img.dtype != np.uint8 or img.ndim not in (2, 3):
            raise ConfigError(f"{path}: not an 8-bit grey or colour image")
        if img.ndim == 3 and img.shape[2] == 4:
            img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
        return Frame(img, "gray" if img.ndim == 2 else "bgr", time.time())

    def close(self) -> None:
        self.files = []
