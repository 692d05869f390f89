"""`unopush calibrate intrinsics|table|robot`: measure a camera and a cell, write versioned files.

  capture --camera top --count N [--every-s S] --out DIR      (frames of a running `unopush camera`)
  intrinsics IMAGES... --board chessboard|charuco --cols C --rows R --square-m S [--marker-m M] --out camera.yaml
  table IMAGES... --intrinsics camera.yaml --layout table_tags.json --out table.json
  touch --host HOST --table-xy X Y --points touched.json    (adds the tip the robot reports, franky)
  robot --points touched.json --out robot.json [--franka-config franka.json]

Each prints a one-line summary (or one JSON object with --json) and writes its file atomically.
Exit codes: 0 written, 2 invalid input or calibration failed."""

from __future__ import annotations

import argparse
import json
import math
import sys

from unopush.calibration.boards import Board
from unopush.client.options import Parser, add_zenoh, prefix_of, zenoh_config
from unopush.errors import ConfigError


def parser() -> argparse.ArgumentParser:
    ap = Parser(prog="unopush calibrate", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="step", required=True)
    cap = sub.add_parser("capture", help="save frames of a running camera endpoint as PNG files")
    cap.add_argument("--camera", default="top", help="camera name in the keys (default top)")
    cap.add_argument("--count", type=int, default=1, help="frames to save (default 1)")
    cap.add_argument("--every-s", type=float, default=0.0, help="at least this long between saved frames")
    cap.add_argument("--timeout-s", type=float, help="give up after this long (default 10 s + count x every-s)")
    cap.add_argument("--out", required=True, help="folder to save into")
    add_zenoh(cap)
    intr = sub.add_parser("intrinsics", help="camera matrix and distortion from board images")
    intr.add_argument("images", nargs="+", help="image files or folders of them")
    intr.add_argument("--board", choices=("chessboard", "charuco"), default="chessboard")
    intr.add_argument("--cols", type=int, required=True, help="inner corners (chessboard) or squares (ChArUco)")
    intr.add_argument("--rows", type=int, required=True, help="inner corners (chessboard) or squares (ChArUco)")
    intr.add_argument("--square-m", type=float, required=True, help="edge of one square as printed (m)")
    intr.add_argument("--marker-m", type=float, default=0.0, help="ChArUco marker edge (m)")
    intr.add_argument("--dictionary", default="DICT_5X5_100", help="ChArUco cv2.aruco dictionary")
    intr.add_argument("--out", required=True, help="OpenCV YAML file to write")
    table = sub.add_parser("table", help="camera pose in the table frame from tags at known positions")
    table.add_argument("images", nargs="+", help="image files or folders of them, all from the fixed camera")
    table.add_argument("--intrinsics", required=True, help="OpenCV YAML of `calibrate intrinsics`")
    table.add_argument("--layout", required=True, help="JSON: tag id -> table x, y, yaw and size (see docs)")
    table.add_argument("--out", required=True, help="JSON file with table_from_camera to write")
    touch = sub.add_parser("touch", help="add the robot's current tip position to a points file (franky)")
    touch.add_argument("--host", required=True, help="robot FCI address")
    touch.add_argument("--table-xy", nargs=2, type=float, required=True, metavar=("X", "Y"),
                       help="table-frame position of the marked point the tip touches (m)")
    touch.add_argument("--points", required=True, help="points file to add to (created if missing)")
    robot = sub.add_parser("robot", help="table frame in the robot base frame from touched points")
    robot.add_argument("--points", required=True, help="JSON: pairs of table-frame and robot-frame tip positions")
    robot.add_argument("--out", required=True, help="JSON file with table_pose to write")
    robot.add_argument("--franka-config", help="also set table_pose in this Franka bridge config file")
    for p in (cap, intr, table, touch, robot):
        p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    return ap


def main(argv: list[str]) -> int:
    a = parser().parse_args(argv)
    try:
        summary = {"capture": _capture, "intrinsics": _intrinsics, "table": _table, "touch": _touch,
                   "robot": _robot}[a.step](a)
    except ConfigError as exc:
        print(f"unopush calibrate {a.step}: {exc}", file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps(summary))
    else:
        print(" ".join(f"{k}={v}" for k, v in summary.items()))
    return 0


def _capture(a: argparse.Namespace) -> dict:
    from pathlib import Path

    from unopush.calibration.capture import capture
    from unopush.errors import TransportError

    timeout = a.timeout_s if a.timeout_s is not None else 10.0 + a.count * a.every_s
    try:
        saved = capture(zenoh_config(a), prefix_of(a), a.camera, Path(a.out), a.count, a.every_s, timeout)
    except TransportError as exc:
        raise ConfigError(str(exc)) from exc
    return {"out": a.out, "saved": len(saved)}


def _intrinsics(a: argparse.Namespace) -> dict:
    from unopush.calibration.files import write_intrinsics
    from unopush.calibration.intrinsics import calibrate_intrinsics, image_files

    board = Board(a.board, a.cols, a.rows, a.square_m, a.marker_m, a.dictionary).validate()
    result = calibrate_intrinsics(image_files(a.images), board)
    i = result.intrinsics
    write_intrinsics(a.out, i, {"board": board.kind, "views": len(result.used)})
    return {"out": a.out, "rms_px": round(i.rms_px or 0.0, 4), "fx": round(i.fx, 3), "fy": round(i.fy, 3),
            "cx": round(i.cx, 3), "cy": round(i.cy, 3), "views": len(result.used),
            "skipped": [str(p) for p in result.skipped]}


def _table(a: argparse.Namespace) -> dict:
    from unopush.calibration.files import read_intrinsics, write_table
    from unopush.calibration.intrinsics import image_files, read_gray
    from unopush.calibration.table import solve_table
    from unopush.calibration.tags import load_layout

    intr = read_intrinsics(a.intrinsics)
    images = [read_gray(p) for p in image_files(a.images)]
    for img in images:
        if img.shape != (intr.height, intr.width):
            raise ConfigError(f"an image is {img.shape[1]}x{img.shape[0]} px, the intrinsics are for "
                              f"{intr.width}x{intr.height}")
    result = solve_table(images, load_layout(a.layout), intr)
    write_table(a.out, result.calibration)
    t = result.calibration.table_from_camera[:3, 3]
    return {"out": a.out, "camera_xyz_m": [round(float(v), 4) for v in t], "rms_mm": round(result.rms_mm, 3),
            "max_mm": round(result.max_mm, 3),
            "per_tag_mm": {str(k): round(v, 3) for k, v in result.per_tag_mm.items()},
            "reprojection_rms_px": round(result.reprojection_rms_px, 4), "unknown_tags": result.unknown_ids}


def _touch(a: argparse.Namespace) -> dict:
    from unopush.calibration.touch import add_point, read_tip

    tip = read_tip(a.host)
    count = add_point(a.points, a.table_xy, tip)
    return {"points": a.points, "count": count, "table": a.table_xy, "robot": [round(v, 5) for v in tip]}


def _robot(a: argparse.Namespace) -> dict:
    from unopush.calibration.files import update_franka_config, write_robot
    from unopush.calibration.robot import fit_table_pose, load_points

    result = fit_table_pose(*load_points(a.points))
    pose = result.table_pose()
    write_robot(a.out, pose, {"residuals_mm": [round(v, 3) for v in result.residuals_mm],
                              "rms_mm": round(result.rms_mm, 3), "max_mm": round(result.max_mm, 3),
                              "tilt_deg": round(result.tilt_deg, 3)})
    if a.franka_config:
        update_franka_config(a.franka_config, pose)
    return {"out": a.out, "table_pose": [round(pose[k], 5) for k in ("x", "y", "z", "yaw")],
            "yaw_deg": round(math.degrees(result.yaw), 3), "rms_mm": round(result.rms_mm, 3),
            "max_mm": round(result.max_mm, 3), "tilt_deg": round(result.tilt_deg, 3)}
