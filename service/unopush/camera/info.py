"""The ``CameraInfo`` a camera endpoint serves: intrinsics from the OpenCV YAML file, the camera pose
from the table calibration file (both written by ``unopush calibrate``)."""

from __future__ import annotations

from unopush.calibration.files import Intrinsics, TableCalibration
from unopush.protocol import CameraInfo


def camera_info(camera: str, intr: Intrinsics, table: TableCalibration) -> CameraInfo:
    return CameraInfo(camera=camera, width=intr.width, height=intr.height, fx=intr.fx, fy=intr.fy, cx=intr.cx,
                      cy=intr.cy, distortion=[float(v) for v in intr.distortion],
                      table_from_camera=[float(v) for v in table.table_from_camera.ravel()],
                      table_height_m=float(table.table_height_m))
