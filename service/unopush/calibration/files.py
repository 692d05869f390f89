"""The versioned calibration files, read and written in one place.

- **Intrinsics**: an OpenCV YAML file (``cv2.FileStorage``) with ``camera_matrix`` (3x3),
  ``distortion_coefficients`` (1xN, OpenCV order), ``image_width``, ``image_height``, plus ``schema``
  and ``rms_reprojection_error_px`` when this project wrote it. Files of other OpenCV tools (without
  ``schema``) are read too.
- **Table**: JSON ``{"schema": 1, "table_from_camera": [16 numbers, row-major], "table_height_m": 0.0,
  ...}``: the camera pose (OpenCV axes) in the table frame, exactly the ``CameraInfo`` fields the
  perception sidecar reads; the camera endpoint serves them.
- **Robot**: JSON ``{"schema": 1, "table_pose": {"x", "y", "z", "yaw"}, ...}``: the table frame in the
  robot base frame, the ``table_pose`` of the Franka bridge's config (``unopush.franka.config``).

Every write goes through a temp file, fsync and rename (``atomic_write_bytes``), so a reader sees the
old file or the whole new one.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from unopush.errors import ConfigError
from unopush.service.model_store import atomic_write_bytes

SCHEMA = 1
ORTHONORMAL_TOL = 1e-4  # the sidecar refuses a rotation further from orthonormal than this


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in OpenCV's pixel convention and the distortion in OpenCV order."""

    camera_matrix: np.ndarray            # 3x3
    distortion: np.ndarray               # (N,), N in {0, 4, 5, 8, 12, 14}
    width: int
    height: int
    rms_px: float | None = None          # RMS reprojection error of the calibration, if known

    @property
    def fx(self) -> float:
        return float(self.camera_matrix[0, 0])

    @property
    def fy(self) -> float:
        return float(self.camera_matrix[1, 1])

    @property
    def cx(self) -> float:
        return float(self.camera_matrix[0, 2])

    @property
    def cy(self) -> float:
        return float(self.camera_matrix[1, 2])


@dataclass(frozen=True)
class TableCalibration:
    """The camera in the table frame: ``table_from_camera`` (4x4) and the table surface's z."""

    table_from_camera: np.ndarray
    table_height_m: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)  # residuals and provenance, as written


def write_intrinsics(path: str | Path, intr: Intrinsics, extra: dict[str, Any] | None = None) -> None:
    import cv2

    fs = cv2.FileStorage("out.yaml", cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY | cv2.FILE_STORAGE_FORMAT_YAML)
    fs.write("schema", SCHEMA)
    fs.write("image_width", int(intr.width))
    fs.write("image_height", int(intr.height))
    fs.write("camera_matrix", np.asarray(intr.camera_matrix, dtype=np.float64))
    fs.write("distortion_coefficients", np.asarray(intr.distortion, dtype=np.float64).reshape(1, -1))
    if intr.rms_px is not None:
        fs.write("rms_reprojection_error_px", float(intr.rms_px))
    for key, value in (extra or {}).items():
        fs.write(key, value)
    atomic_write_bytes(Path(path), fs.releaseAndGetString().encode())


def read_intrinsics(path: str | Path) -> Intrinsics:
    """The intrinsics of an OpenCV YAML/XML file; ConfigError naming what is wrong."""
    import cv2

    if not Path(path).is_file():
        raise ConfigError(f"intrinsics file {path} not found")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except cv2.error as exc:
        raise ConfigError(f"cannot read intrinsics {path}: {exc}") from exc
    try:
        schema = fs.getNode("schema")
        if not schema.empty() and int(schema.real()) != SCHEMA:
            raise ConfigError(f"intrinsics {path}: schema {schema.real():g}, this version reads {SCHEMA}")
        K = fs.getNode("camera_matrix").mat()
        dist = fs.getNode("distortion_coefficients").mat()
        width, height = fs.getNode("image_width").real(), fs.getNode("image_height").real()
        rms = fs.getNode("rms_reprojection_error_px")
        rms_px = None if rms.empty() else float(rms.real())
    finally:
        fs.release()
    if K is None or K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise ConfigError(f"intrinsics {path}: camera_matrix must be a finite 3x3 matrix with fx, fy > 0")
    dist = np.zeros(0) if dist is None else dist.astype(np.float64).ravel()
    if dist.size not in (0, 4, 5, 8, 12, 14) or not np.all(np.isfinite(dist)):
        raise ConfigError(f"intrinsics {path}: distortion_coefficients must be 0, 4, 5, 8, 12 or 14 finite numbers")
    if not (width >= 1 and height >= 1 and width == int(width) and height == int(height)):
        raise ConfigError(f"intrinsics {path}: image_width and image_height must be positive integers")
    return Intrinsics(K.astype(np.float64), dist, int(width), int(height), rms_px)


def check_rigid(T: np.ndarray, what: str) -> np.ndarray:
    """``T`` as a 4x4 float array if it is a rigid transform (the sidecar's own check), else ConfigError."""
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ConfigError(f"{what}: must be 16 finite numbers (row-major 4x4)")
    if not np.allclose(T[3], [0, 0, 0, 1]):
        raise ConfigError(f"{what}: last row must be 0 0 0 1")
    R = T[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > ORTHONORMAL_TOL or np.linalg.det(R) < 0:
        raise ConfigError(f"{what}: rotation is not orthonormal")
    return T


def write_table(path: str | Path, calib: TableCalibration) -> None:
    T = check_rigid(calib.table_from_camera, "table_from_camera")
    doc = {"schema": SCHEMA, "table_from_camera": [float(v) for v in T.ravel()],
           "table_height_m": float(calib.table_height_m), **calib.extra}
    _write_json(path, doc)


def read_table(path: str | Path) -> TableCalibration:
    doc = _read_versioned(path)
    T = doc.get("table_from_camera")
    if not (isinstance(T, list) and len(T) == 16 and all(_is_number(v) for v in T)):
        raise ConfigError(f"{path}: table_from_camera must be a list of 16 numbers (row-major 4x4)")
    height = doc.get("table_height_m", 0.0)
    if not _is_number(height):
        raise ConfigError(f"{path}: table_height_m must be a number")
    T = check_rigid(np.array(T, dtype=np.float64).reshape(4, 4), f"{path}: table_from_camera")
    extra = {k: v for k, v in doc.items() if k not in ("schema", "table_from_camera", "table_height_m")}
    return TableCalibration(T, float(height), extra)


def write_robot(path: str | Path, table_pose: dict[str, float], extra: dict[str, Any]) -> None:
    _write_json(path, {"schema": SCHEMA, "table_pose": table_pose, **extra})


def update_franka_config(path: str | Path, table_pose: dict[str, float]) -> None:
    """Set ``table_pose`` in a Franka bridge config file (``--franka-config``), keeping its other
    fields; the file is created if missing. The bridge's loader refuses unknown keys, so no
    ``schema`` goes into this file."""
    p = Path(path)
    doc: dict[str, Any] = {}
    if p.exists():
        try:
            doc = json.loads(p.read_text())
        except (OSError, ValueError) as exc:
            raise ConfigError(f"cannot read Franka config {p}: {exc}") from exc
        if not isinstance(doc, dict):
            raise ConfigError(f"Franka config {p} must be a JSON object")
    doc["table_pose"] = table_pose
    atomic_write_bytes(p, (json.dumps(doc, indent=2) + "\n").encode())


def read_json(path: str | Path) -> Any:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot read {path}: {exc}") from exc


def _read_versioned(path: str | Path) -> dict[str, Any]:
    doc = read_json(path)
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: must be a JSON object")
    if doc.get("schema") != SCHEMA or type(doc.get("schema")) is not int:
        raise ConfigError(f"{path}: schema must be {SCHEMA}, got {doc.get('schema')!r}")
    return doc


def _write_json(path: str | Path, doc: dict[str, Any]) -> None:
    atomic_write_bytes(Path(path), (json.dumps(doc, indent=2) + "\n").encode())


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
