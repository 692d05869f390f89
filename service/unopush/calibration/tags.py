"""AprilTags lying flat on the table at known positions: the layout file and their detection.

Layout file (JSON)::

    {"schema": 1, "family": "tag36h11", "size_m": 0.05, "table_height_m": 0.0,
     "tags": [{"id": 10, "x": -0.15, "y": 0.10, "yaw": 0.0}, {"id": 11, "x": 0.15, "y": -0.1, "yaw": 1.57,
              "size_m": 0.08}]}

``x, y`` is the tag centre in the table frame (m), ``yaw`` the direction of the tag's +x axis (to the
right of the print viewed upright) about table z (rad), ``size_m`` the edge of its black border (a
tag's own value wins over the file's), ``z`` (optional, default 0) the height of the print above the
table surface. The tag frame is the sidecar's (docs/perception.md, "Geometry").

Detection uses cv2.aruco's AprilTag dictionaries with sub-pixel corner refinement. cv2.aruco's
marker is the AprilTag rotated by 180 degrees (same id), so its corner order differs from
libapriltag's; :data:`ARUCO_CORNERS_IN_TAG` maps it to the tag frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from unopush.calibration.files import SCHEMA, read_json
from unopush.errors import ConfigError

ARUCO_DICTIONARIES = {"tag36h11": "DICT_APRILTAG_36h11", "tag25h9": "DICT_APRILTAG_25h9",
                      "tag16h5": "DICT_APRILTAG_16h5"}
# cv2.aruco's corners 0..3 of an AprilTag, in units of the tag size, tag frame (x right, y down the print)
ARUCO_CORNERS_IN_TAG = np.array([[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]])


@dataclass(frozen=True)
class PlacedTag:
    id: int
    x: float
    y: float
    yaw: float
    size_m: float
    z: float = 0.0

    def corners_in_table(self) -> np.ndarray:
        """The 4 corners (aruco order) in the table frame, 4x3: the print's +y (down) is (sin, -cos)
        on the table, since the tag faces up."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        x_axis, y_axis = np.array([c, s]), np.array([s, -c])
        uv = ARUCO_CORNERS_IN_TAG * self.size_m
        xy = np.array([self.x, self.y]) + uv[:, :1] * x_axis + uv[:, 1:] * y_axis
        return np.hstack([xy, np.full((4, 1), self.z)])


@dataclass(frozen=True)
class TagLayout:
    family: str
    tags: dict[int, PlacedTag]
    table_height_m: float = 0.0


def load_layout(path: str) -> TagLayout:
    doc = read_json(path)
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise ConfigError(f"{path}: a JSON object with \"schema\": {SCHEMA} expected")
    family = doc.get("family", "tag36h11")
    if family not in ARUCO_DICTIONARIES:
        raise ConfigError(f"{path}: family {family!r} has no cv2.aruco dictionary "
                          f"(have {', '.join(ARUCO_DICTIONARIES)})")
    default_size = doc.get("size_m")
    tags: dict[int, PlacedTag] = {}
    for i, t in enumerate(doc.get("tags") or []):
        try:
            tag = PlacedTag(id=int(t["id"]), x=float(t["x"]), y=float(t["y"]), yaw=float(t.get("yaw", 0.0)),
                            size_m=float(t.get("size_m", default_size)), z=float(t.get("z", 0.0)))
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"{path}: tags[{i}] needs id, x, y (yaw, size_m, z optional): {exc}") from exc
        if not (tag.size_m > 0 and all(map(math.isfinite, (tag.x, tag.y, tag.yaw, tag.size_m, tag.z)))):
            raise ConfigError(f"{path}: tags[{i}]: finite numbers and a positive size_m expected")
        if tag.id in tags:
            raise ConfigError(f"{path}: tag id {tag.id} listed twice")
        tags[tag.id] = tag
    if not tags:
        raise ConfigError(f"{path}: no tags")
    return TagLayout(family, tags, float(doc.get("table_height_m", 0.0)))


def detect_tags(gray: np.ndarray, family: str = "tag36h11") -> dict[int, np.ndarray]:
    """Tag id -> its 4 corners (aruco order, 4x2 pixels, OpenCV convention) in a grey image."""
    import cv2

    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, ARUCO_DICTIONARIES[family]))
    corners, ids, _ = cv2.aruco.ArucoDetector(dictionary, params).detectMarkers(gray)
    if ids is None:
        return {}
    return {int(i): c.reshape(4, 2).astype(np.float64) for i, c in zip(ids.ravel(), corners, strict=True)}
