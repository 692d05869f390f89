"""`unopush camera (--device DEV | --video FILE | --folder DIR | --realsense [SERIAL]) [--intrinsics camera.yaml
--table table.json] [--camera top] [-e ROUTER] [--prefix PREFIX] [...]`: serve camera/<cam>/image and
camera/<cam>/info for the perception sidecar. Prints ``READY camera <prefix>/camera/<cam>`` when it serves;
SIGINT/SIGTERM stop it. A replay without --loop ends the process (exit 0) after its last frame.

Without --table (and --intrinsics), frames are served but no camera info (the sidecar then computes no
poses): enough to record the images `unopush calibrate intrinsics` and `unopush calibrate table` need.

Exit codes: 0 clean stop, 2 invalid configuration (or a source that cannot be opened), 3 no Zenoh router."""

from __future__ import annotations

import argparse
import logging
import sys

from unopush.client.options import Parser, add_log_level, add_zenoh, prefix_of, zenoh_config
from unopush.endpoint.process import serve_until_signal
from unopush.errors import ConfigError


def parser() -> argparse.ArgumentParser:
    ap = Parser(prog="unopush camera", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--device", metavar="DEV", help="V4L2/UVC device: /dev/videoN or its index N")
    src.add_argument("--video", metavar="FILE", help="replay a video file")
    src.add_argument("--folder", metavar="DIR", help="replay the images of a folder in name order")
    src.add_argument("--realsense", metavar="SERIAL", nargs="?", const="",
                     help="an Intel RealSense colour stream (the first device without SERIAL; needs pyrealsense2)")
    ap.add_argument("--camera", default="top", help="camera name in the keys (default top)")
    ap.add_argument("--intrinsics", help="OpenCV YAML: camera_matrix, distortion_coefficients, image_width, "
                    "image_height (unopush calibrate intrinsics); needed with --table")
    ap.add_argument("--table", help="table calibration JSON with table_from_camera (unopush calibrate table)")
    ap.add_argument("--encoding", choices=("mono8", "rgb8"), default="mono8", help="published pixels (default mono8)")
    ap.add_argument("--width", type=int, help="live sources: requested frame width")
    ap.add_argument("--height", type=int, help="live sources: requested frame height")
    ap.add_argument("--rate-hz", type=float, help="live: requested frame rate; replays: playback rate "
                    "(default the video's rate, 10 Hz for a folder; 0: as fast as possible)")
    ap.add_argument("--exposure", type=float, help="live: manual exposure in the driver's units")
    ap.add_argument("--loop", action="store_true", help="replays: start again at the end")
    add_zenoh(ap)
    add_log_level(ap, "WARNING")
    return ap


FOLDER_RATE_HZ = 10.0


def main(argv: list[str]) -> int:
    a = parser().parse_args(argv)
    logging.basicConfig(level=a.log_level, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    from unopush.camera.endpoint import CameraEndpoint, CameraSettings
    from unopush.camera.sources import SourceSpec, open_source

    try:
        zenoh = zenoh_config(a)
        zenoh.to_zenoh()  # refuse bad Zenoh options before the camera is opened
        info, reason = _info(a)
        kind = next(k for k in ("device", "video", "folder", "realsense") if getattr(a, k) is not None)
        rate = a.rate_hz if a.rate_hz is not None or kind != "folder" else FOLDER_RATE_HZ
        spec = SourceSpec(kind, getattr(a, kind), a.width, a.height, rate, a.exposure, a.loop)
        settings = CameraSettings(camera=a.camera, prefix=prefix_of(a), encoding=a.encoding, rate_hz=rate)
        endpoint = CameraEndpoint(settings, open_source(spec), zenoh, info, reason)
        return serve_until_signal("camera", endpoint, f"READY camera {settings.prefix}/camera/{a.camera}",
                                  lambda: endpoint.thread is not None and endpoint.thread.is_alive())
    except ConfigError as exc:
        print(f"unopush camera: invalid configuration: {exc}", file=sys.stderr)
        return 2


def _info(a: argparse.Namespace):
    """The CameraInfo to serve (None without --table) and why there is none."""
    from unopush.calibration.files import read_intrinsics, read_table
    from unopush.camera.info import camera_info

    if a.intrinsics is None:
        if a.table is not None:
            raise ConfigError("--table needs --intrinsics")
        return None, "no calibration (--intrinsics, --table): frames only"
    intr = read_intrinsics(a.intrinsics)
    if a.table is None:
        return None, "no table calibration (--table): frames only"
    return camera_info(a.camera, intr, read_table(a.table)), "ok"
