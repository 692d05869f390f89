"""Synthetic renders with a known camera for the calibration tests: a chessboard in front of the
camera, AprilTags lying flat on the table. Exact homographies texture -> image, rendered at 4x the
resolution (pixel centres mapped exactly, OpenCV convention) and area-averaged down."""

from __future__ import annotations

import cv2
import numpy as np
from unopush.bench.perception import apriltag_texture

SUPERSAMPLE = 4


def rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    return cv2.Rodrigues(np.array([rx, 0.0, 0.0]))[0] @ cv2.Rodrigues(np.array([0.0, ry, 0.0]))[0] @ \
        cv2.Rodrigues(np.array([0.0, 0.0, rz]))[0]


def _warp(tex: np.ndarray, H_plane: np.ndarray, size: tuple[int, int], canvas: np.ndarray | None,
          background: int) -> np.ndarray:
    """``tex`` through ``H_plane`` (texel -> image pixel) onto a 4x canvas."""
    F = SUPERSAMPLE
    S_F = np.array([[F, 0, (F - 1) / 2], [0, F, (F - 1) / 2], [0, 0, 1.0]])
    H = S_F @ H_plane
    dsize = (size[0] * F, size[1] * F)
    warped = cv2.warpPerspective(tex, H, dsize, flags=cv2.INTER_LINEAR, borderValue=background)
    if canvas is None:
        return warped
    mask = cv2.warpPerspective(np.full(tex.shape, 255, np.uint8), H, dsize, flags=cv2.INTER_NEAREST)
    return np.where(mask > 0, warped, canvas)


def _finish(hi: np.ndarray, size: tuple[int, int], noise: float, rng: np.random.Generator) -> np.ndarray:
    img = cv2.resize(hi, size, interpolation=cv2.INTER_AREA).astype(np.float32)
    img += rng.normal(0, noise, img.shape).astype(np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def chessboard_image(K: np.ndarray, R: np.ndarray, t: np.ndarray, cols: int, rows: int, square_m: float,
                     size: tuple[int, int], rng: np.random.Generator, noise: float = 1.0) -> np.ndarray:
    """A board of (cols+1) x (rows+1) squares, its first inner corner at the board origin, seen by
    ``x_cam = R x_board + t``."""
    P, M = 40, 40  # texels per square, white margin
    tex = np.full((M * 2 + P * (rows + 1), M * 2 + P * (cols + 1)), 255, np.uint8)
    for j in range(rows + 1):
        for i in range(cols + 1):
            if (i + j) % 2 == 0:
                tex[M + j * P:M + (j + 1) * P, M + i * P:M + (i + 1) * P] = 0
    s = square_m / P
    A = np.array([[s, 0, 0.5 * s - (M + P) * s], [0, s, 0.5 * s - (M + P) * s], [0, 0, 1.0]])
    H = K @ np.column_stack([R[:, 0], R[:, 1], t]) @ A
    return _finish(_warp(tex, H, size, None, 120), size, noise, rng)


def charuco_image(K: np.ndarray, R: np.ndarray, t: np.ndarray, board, size: tuple[int, int],
                  rng: np.random.Generator, noise: float = 1.0) -> np.ndarray:
    """A cv2.aruco.CharucoBoard, its origin at the corner of its first square, seen by ``x_cam = R x_board + t``."""
    P, M = 60, 40  # texels per square, white margin
    cols, rows = board.getChessboardSize()
    tex = board.generateImage((cols * P + 2 * M, rows * P + 2 * M), marginSize=M)
    s = board.getSquareLength() / P
    A = np.array([[s, 0, 0.5 * s - M * s], [0, s, 0.5 * s - M * s], [0, 0, 1.0]])
    H = K @ np.column_stack([R[:, 0], R[:, 1], t]) @ A
    return _finish(_warp(tex, H, size, None, 120), size, noise, rng)


def tags_on_table(K: np.ndarray, table_from_camera: np.ndarray, tags: list[dict], size: tuple[int, int],
                  rng: np.random.Generator, noise: float = 1.0) -> np.ndarray:
    """Tags ``{id, x, y, yaw, size_m}`` facing up on the table plane z = 0, seen by the camera."""
    R_ct = table_from_camera[:3, :3].T
    t_ct = -R_ct @ table_from_camera[:3, 3]
    hi = None
    for tag in tags:
        tex = apriltag_texture(tag["id"])
        cell = tag["size_m"] / 8.0
        s = 10.0 * cell / tex.shape[0]
        A = np.array([[s, 0, 0.5 * s - 5 * cell], [0, s, 0.5 * s - 5 * cell], [0, 0, 1.0]])
        yaw = tag["yaw"]
        x_axis, y_axis = np.array([np.cos(yaw), np.sin(yaw), 0.0]), np.array([np.sin(yaw), -np.cos(yaw), 0.0])
        centre = np.array([tag["x"], tag["y"], 0.0])
        H = K @ np.column_stack([R_ct @ x_axis, R_ct @ y_axis, R_ct @ centre + t_ct]) @ A
        if hi is None:
            hi = np.full((size[1] * SUPERSAMPLE, size[0] * SUPERSAMPLE), 150, np.uint8)
        hi = _warp(tex, H, size, hi, 150)
    return _finish(hi, size, noise, rng)
