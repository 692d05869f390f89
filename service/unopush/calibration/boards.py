"""Calibration boards: where a printed chessboard's or ChArUco board's corners lie on the board
(metres, z = 0) and where an image shows them (pixels, OpenCV convention)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from unopush.errors import ConfigError

SUBPIX_CRITERIA = (3, 100, 1e-4)  # cv2.TERM_CRITERIA_EPS | MAX_ITER, iterations, epsilon (px)


@dataclass(frozen=True)
class Board:
    """``cols`` x ``rows`` counts *squares* for ChArUco (as cv2.aruco.CharucoBoard) and *inner
    corners* for a chessboard (as cv2.findChessboardCorners)."""

    kind: Literal["chessboard", "charuco"]
    cols: int
    rows: int
    square_m: float
    marker_m: float = 0.0                    # ChArUco only
    dictionary: str = "DICT_5X5_100"         # ChArUco only, a cv2.aruco predefined dictionary

    def validate(self) -> Board:
        if self.cols < 2 or self.rows < 2 or not self.square_m > 0:
            raise ConfigError("board: cols and rows must be at least 2 and square_m positive")
        if self.kind == "charuco":
            charuco_available()
            if not 0 < self.marker_m < self.square_m:
                raise ConfigError("board: a ChArUco board needs 0 < marker_m < square_m")
        return self

    def chessboard_points(self) -> np.ndarray:
        """Inner corners in OpenCV's order (row by row), metres, z = 0."""
        grid = np.mgrid[0:self.cols, 0:self.rows].T.reshape(-1, 2)
        return np.hstack([grid * self.square_m, np.zeros((len(grid), 1))]).astype(np.float32)


def charuco_available() -> None:
    import cv2

    if not hasattr(cv2, "aruco") or not hasattr(cv2.aruco, "CharucoDetector"):
        raise ConfigError("ChArUco boards need cv2.aruco.CharucoDetector (OpenCV >= 4.7); use a chessboard")


def detect(board: Board, gray: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(object points Nx3, image points Nx2) of the board in a grey image, or None if not found."""
    return _detect_charuco(board, gray) if board.kind == "charuco" else _detect_chessboard(board, gray)


def _detect_chessboard(board: Board, gray: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    import cv2

    size = (board.cols, board.rows)
    found, corners = cv2.findChessboardCorners(gray, size, cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not found:
        return None
    corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), SUBPIX_CRITERIA)
    return board.chessboard_points(), corners.reshape(-1, 2).astype(np.float32)


def _detect_charuco(board: Board, gray: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    import cv2

    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, board.dictionary))
    charuco = cv2.aruco.CharucoBoard((board.cols, board.rows), board.square_m, board.marker_m, dictionary)
    corners, ids, _, _ = cv2.aruco.CharucoDetector(charuco).detectBoard(gray)
    if ids is None or len(ids) < 6:  # fewer corners than this constrain a view too little
        return None
    obj, img = charuco.matchImagePoints(corners, ids)
    return obj.reshape(-1, 3).astype(np.float32), img.reshape(-1, 2).astype(np.float32)
