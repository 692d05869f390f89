"""``unopush calibrate intrinsics``: the pinhole intrinsics and distortion from images of a board."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from unopush.calibration.boards import Board, detect
from unopush.calibration.files import Intrinsics
from unopush.errors import ConfigError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")
MIN_VIEWS = 3


@dataclass(frozen=True)
class IntrinsicsResult:
    intrinsics: Intrinsics
    used: list[Path]          # images in which the board was found
    skipped: list[Path]       # images without the board
    per_view_rms_px: list[float]


def image_files(paths: list[str | Path]) -> list[Path]:
    """Image files named, or inside the folders named, sorted by name; ConfigError if there are none."""
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            out += sorted(f for f in p.iterdir() if f.suffix.lower() in IMAGE_SUFFIXES)
        elif p.is_file():
            out.append(p)
        else:
            raise ConfigError(f"{p}: no such file or folder")
    if not out:
        raise ConfigError(f"no images ({', '.join(IMAGE_SUFFIXES)}) in {', '.join(map(str, paths))}")
    return out


def read_gray(path: Path) -> np.ndarray:
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise ConfigError(f"cannot read image {path}")
    return img


def calibrate_intrinsics(paths: list[Path], board: Board) -> IntrinsicsResult:
    """Detect the board in every image, then ``cv2.calibrateCamera`` (k1 k2 p1 p2 k3)."""
    import cv2

    obj_points, img_points, used, skipped, size = [], [], [], [], None
    for path in paths:
        gray = read_gray(path)
        if size is not None and gray.shape[::-1] != size:
            raise ConfigError(f"{path}: {gray.shape[1]}x{gray.shape[0]} px, the first image was {size[0]}x{size[1]}")
        size = gray.shape[::-1]
        found = detect(board, gray)
        if found is None:
            skipped.append(path)
            continue
        obj_points.append(found[0])
        img_points.append(found[1])
        used.append(path)
    if len(used) < MIN_VIEWS:
        raise ConfigError(f"the board was found in {len(used)} of {len(paths)} images; at least {MIN_VIEWS} are needed")
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj_points, img_points, size, None, None)
    per_view = []
    for obj, img, r, t in zip(obj_points, img_points, rvecs, tvecs, strict=True):
        proj, _ = cv2.projectPoints(obj, r, t, K, dist)
        per_view.append(float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1)))))
    intr = Intrinsics(K, dist.ravel(), int(size[0]), int(size[1]), float(rms))
    return IntrinsicsResult(intr, used, skipped, per_view)
