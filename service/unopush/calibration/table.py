"""``unopush calibrate table``: the camera pose in the table frame from tags at known table positions.

All corners of all known tags in all images (one fixed camera) go into one PnP: SQPnP for a global
start, then Levenberg-Marquardt on the reprojection error. Residuals are metric: each detected corner's
ray is cut with its tag's plane under the solved pose and compared with where the corner lies (mm)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from unopush.calibration.files import Intrinsics, TableCalibration
from unopush.calibration.tags import TagLayout, detect_tags
from unopush.errors import ConfigError


@dataclass(frozen=True)
class TableResult:
    calibration: TableCalibration
    rms_mm: float
    max_mm: float
    per_tag_mm: dict[int, float]      # RMS corner residual of each tag (over images)
    reprojection_rms_px: float
    unknown_ids: list[int]            # detected but not in the layout


def solve_table(images: list[np.ndarray], layout: TagLayout, intr: Intrinsics) -> TableResult:
    """The camera in the table frame from grey images taken by one fixed camera."""
    import cv2

    obj, img, owner, unknown = [], [], [], set()
    for gray in images:
        for tag_id, corners in detect_tags(gray, layout.family).items():
            tag = layout.tags.get(tag_id)
            if tag is None:
                unknown.add(tag_id)
                continue
            obj.append(tag.corners_in_table())
            img.append(corners)
            owner += [tag_id] * 4
    if not obj:
        raise ConfigError(f"none of the tags {sorted(layout.tags)} was found in the images")
    P, p = np.vstack(obj), np.vstack(img)
    K, dist = intr.camera_matrix, intr.distortion
    ok, rvec, tvec = cv2.solvePnP(P, p, K, dist, flags=cv2.SOLVEPNP_SQPNP)
    if not ok:
        raise ConfigError("solvePnP found no camera pose for the detected tags")
    rvec, tvec = cv2.solvePnPRefineLM(P, p, K, dist, rvec, tvec)
    R, _ = cv2.Rodrigues(rvec)
    table_from_camera = np.eye(4)
    table_from_camera[:3, :3] = R.T
    table_from_camera[:3, 3] = (-R.T @ tvec).ravel()
    proj, _ = cv2.projectPoints(P, rvec, tvec, K, dist)
    reproj = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - p) ** 2, axis=1))))
    err_mm = 1000 * np.linalg.norm(rays_on_planes(p, P[:, 2], table_from_camera, intr) - P[:, :2], axis=1)
    owner_arr = np.array(owner)
    per_tag = {int(t): float(np.sqrt(np.mean(err_mm[owner_arr == t] ** 2))) for t in sorted(set(owner))}
    rms, worst = float(np.sqrt(np.mean(err_mm ** 2))), float(err_mm.max())
    extra = {"residuals_mm": {"rms": round(rms, 3), "max": round(worst, 3),
                              "per_tag": {str(t): round(v, 3) for t, v in per_tag.items()}},
             "reprojection_rms_px": round(reproj, 4), "tags_used": sorted(per_tag), "images": len(images)}
    calib = TableCalibration(table_from_camera, layout.table_height_m, extra)
    return TableResult(calib, rms, worst, per_tag, reproj, sorted(unknown))


def rays_on_planes(pixels: np.ndarray, z: np.ndarray, table_from_camera: np.ndarray, intr: Intrinsics) -> np.ndarray:
    """Where the camera rays through ``pixels`` (Nx2) meet the planes ``z`` (N) of the table frame: Nx2."""
    import cv2

    norm = cv2.undistortPoints(pixels.reshape(-1, 1, 2), intr.camera_matrix, intr.distortion).reshape(-1, 2)
    rays = table_from_camera[:3, :3] @ np.hstack([norm, np.ones((len(norm), 1))]).T  # 3xN, table frame
    origin = table_from_camera[:3, 3]
    scale = (z - origin[2]) / rays[2]
    return (origin[:2, None] + rays[:2] * scale).T
