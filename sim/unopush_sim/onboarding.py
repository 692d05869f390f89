"""`unopush objects add SPEC.json`: a new object onboarded in one step (docs/objects.md).

Validates the spec (relative mesh files resolve against the spec's folder), refuses a tag whose white
border does not fit on the face it is placed on, adds or updates the object's entry in the user's tag
map (seeded from the shipped map, written atomically) and writes the printable tag as a PNG at true
size: its dpi is in the file (pHYs chunk) and the physical sizes are in its name, in a ``.txt`` next to
it and in the output."""

from __future__ import annotations

import argparse
import struct
import sys
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from unopush.errors import SpecError, UnoPushError
from unopush.paths import user_path
from unopush.service.model_store import atomic_write_bytes
from unopush.tagmap import read_tag_map, shipped_tag_map_path, upsert_tag, user_tag_map_path, write_tag_map

from unopush_sim.spec import TAG_BORDER_CELLS, TAG_CELLS, ObjectSpec, load_spec_file, square_on_faces

TARGET_DPI = 600          # print resolution the tag is rendered for (the exact value is in the file)
MARGIN_CELLS = 1          # white margin outside the plate, where the grey cut line is drawn
CUT_LINE_GREY = 160
INCH_M = 0.0254


@dataclass(frozen=True)
class PrintableTag:
    png: bytes
    pixels_per_metre: int
    side_px: int
    tag_mm: float      # black square
    plate_mm: float    # with its white border: the part that must lie on the face
    image_mm: float    # the whole image, cut line margin included

    @property
    def dpi(self) -> float:
        return self.pixels_per_metre * INCH_M

    def describe(self) -> str:
        return (f"print at 100 % (no fit-to-page): black square {self.tag_mm:.1f} mm, with its white border "
                f"{self.plate_mm:.1f} mm (cut along the grey line), image {self.image_mm:.1f} mm at {self.dpi:.0f} dpi")


def tag_entry(spec: ObjectSpec) -> dict[str, Any]:
    """The object's entry in the tag map, as the perception sidecar reads it (docs/perception.md)."""
    tag = spec.tag
    return {"id": tag.id, "object": spec.name, "size_m": tag.size_m, "height_m": spec.tag_height_m,
            "offset_xy_m": list(tag.offset_xy_m), "yaw_rad": tag.yaw_rad}


def check_plate_fits(spec: ObjectSpec) -> None:
    """The spec already requires the black square on the face; a printed tag also needs its white border
    there (the detector needs the quiet zone, and an overhanging label bends)."""
    tag = spec.tag
    if not square_on_faces(tag, spec.parts, spec.tag_height_m, tag.plate_m):
        raise SpecError(f"the {tag.size_m * 1000:.1f} mm tag {tag.id} with its white border is "
                        f"{tag.plate_m * 1000:.1f} mm, which does not fit on the top face at "
                        f"z = {spec.tag_height_m:.4f} m around {list(tag.offset_xy_m)}: use a smaller "
                        "tag.size_m or move tag.offset_xy_m", "tag")


def apriltag_pixels(tag_id: int, cell_px: int) -> np.ndarray:
    """The tag36h11 tag with its one-cell white border, uint8, row 0 on top as printed.

    OpenCV's DICT_APRILTAG_36h11 marker is the AprilTag turned by 180 degrees (as the sim textures it,
    sim/unopush_sim/scene.py), hence the rotation."""
    import cv2

    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    marker = np.rot90(cv2.aruco.generateImageMarker(d, tag_id, TAG_CELLS * cell_px, borderBits=1), 2)
    b = TAG_BORDER_CELLS * cell_px
    return cv2.copyMakeBorder(np.ascontiguousarray(marker), b, b, b, b, cv2.BORDER_CONSTANT, value=255)


def with_dpi(png: bytes, pixels_per_metre: int) -> bytes:
    """``png`` with a pHYs chunk (physical pixel size) right after its IHDR chunk."""
    ihdr_end = 8 + 4 + 4 + 13 + 4   # signature, then IHDR: length, type, 13 data bytes, CRC
    body = b"pHYs" + struct.pack(">IIB", pixels_per_metre, pixels_per_metre, 1)  # unit 1: metre
    chunk = struct.pack(">I", 9) + body + struct.pack(">I", zlib.crc32(body))
    return png[:ihdr_end] + chunk + png[ihdr_end:]


def printable_tag(tag_id: int, size_m: float, dpi: float = TARGET_DPI) -> PrintableTag:
    """The tag at true size: whole pixels per cell, and the pixel pitch in the file chosen so that a
    cell prints exactly ``size_m / 8`` (to the PNG's 1 pixel/m resolution)."""
    import cv2

    cell_m = size_m / TAG_CELLS
    cell_px = max(4, round(cell_m / INCH_M * dpi))
    tag = apriltag_pixels(tag_id, cell_px)
    m = MARGIN_CELLS * cell_px
    image = cv2.copyMakeBorder(tag, m, m, m, m, cv2.BORDER_CONSTANT, value=255)
    side = image.shape[0]
    cv2.rectangle(image, (m - 1, m - 1), (side - m, side - m), CUT_LINE_GREY, 1)  # just outside the plate
    ok, encoded = cv2.imencode(".png", image)
    if not ok:
        raise UnoPushError("could not encode the tag PNG")
    ppm = round(cell_px / cell_m)
    return PrintableTag(png=with_dpi(encoded.tobytes(), ppm), pixels_per_metre=ppm, side_px=side,
                        tag_mm=TAG_CELLS * cell_px / ppm * 1000,
                        plate_mm=(TAG_CELLS + 2 * TAG_BORDER_CELLS) * cell_px / ppm * 1000,
                        image_mm=side / ppm * 1000)


def default_png_name(spec: ObjectSpec) -> str:
    return f"tag36h11-{spec.tag.id}-{spec.name}-{spec.tag.size_m * 1000:g}mm.png"


def onboard(spec_file: Path, tags_file: Path, png_file: Path | None) -> list[str]:
    """Add or update ``spec_file``'s object in ``tags_file`` and write its tag; the lines to print."""
    spec = load_spec_file(spec_file)
    check_plate_fits(spec)
    doc = read_tag_map(tags_file if tags_file.is_file() else shipped_tag_map_path())
    doc, action = upsert_tag(doc, tag_entry(spec))
    tag = printable_tag(spec.tag.id, spec.tag.size_m)
    png = png_file or Path.cwd() / default_png_name(spec)
    write_tag_map(tags_file, doc)
    atomic_write_bytes(png, tag.png)
    atomic_write_bytes(png.with_suffix(".txt"), (f"tag36h11 id {spec.tag.id} for object {spec.name}: "
                                                 f"{tag.describe()}\n").encode())
    return [f"object {spec.name}: tag36h11 id {spec.tag.id} {action} in the tag map {tags_file}",
            f"printable tag: {png}",
            f"  {tag.describe()}",
            f"  stick it on the top face centred at {list(spec.tag.offset_xy_m)} m in the object frame, upright "
            f"as seen from above with its right edge toward the object's +x (turned by {spec.tag.yaw_rad:g} rad)",
            f"next: unopush up --object {spec_file} --tags {tags_file}, then "
            f"unopush learn --save-as <model name> (docs/objects.md)"]


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="unopush objects add", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", metavar="SPEC.json", help="the object spec (docs/objects.md)")
    p.add_argument("--tags", metavar="FILE", help=f"the tag map to update (default {user_tag_map_path()}; "
                   "created from the shipped map if missing)")
    p.add_argument("--out-tag", metavar="PNG", help="where to write the printable tag (default: "
                   "tag36h11-<id>-<object>-<size>mm.png in the current directory)")
    args = p.parse_args(argv)
    tags = user_path(args.tags) if args.tags else user_tag_map_path()
    try:
        lines = onboard(user_path(args.spec), tags, user_path(args.out_tag) if args.out_tag else None)
    except UnoPushError as exc:
        print(f"unopush objects add: {exc}", file=sys.stderr)
        return 1
    print("\n".join(lines))
    return 0
