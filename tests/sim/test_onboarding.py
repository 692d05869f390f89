"""`unopush objects add`: spec -> tag map entry -> a printable tag that decodes to the right id at the
stated size; an oversized tag is refused; relative mesh paths resolve against the spec's folder."""

from __future__ import annotations

import copy
import json
import struct
from pathlib import Path

import cv2
import numpy as np
import pytest
from unopush.cli import main as cli_main
from unopush.errors import ConfigError, SpecError
from unopush.tagmap import read_tag_map, shipped_tag_map_path
from unopush_sim import onboarding
from unopush_sim import spec as specs

from tests.sim.test_spec import _prism_file


def _write_spec(folder: Path, name: str = "MyBox", **over) -> Path:
    data = copy.deepcopy(specs.builtin_spec_data("D"))  # 0.175 x 0.089 x 0.038 box, tag 50 mm on top
    data.update(name=name, **over)
    path = folder / f"{name}.json"
    path.write_text(json.dumps(data))
    return path


def _pixels_per_metre(png: Path) -> int:
    data = png.read_bytes()
    at = data.index(b"pHYs")
    x, y, unit = struct.unpack(">IIB", data[at + 4:at + 13])
    assert x == y and unit == 1  # square pixels, in metres
    return x


def _decode(png: Path) -> tuple[int, float]:
    """The one tag36h11 id in the image and its black square's mean side in pixels."""
    image = cv2.imread(str(png), cv2.IMREAD_GRAYSCALE)
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11))
    corners, ids, _ = detector.detectMarkers(image)
    assert ids is not None and len(ids) == 1
    c = corners[0][0]
    return int(np.ravel(ids)[0]), float(np.mean(np.linalg.norm(c - np.roll(c, 1, axis=0), axis=1)))


def test_add_round_trip_spec_to_tag_map_to_a_true_size_tag(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.chdir(tmp_path)
    spec = _write_spec(tmp_path, tag={"id": 17, "size_m": 0.04, "offset_xy_m": [0.05, 0.0]})
    assert cli_main(["objects", "add", "MyBox.json"]) == 0
    out = capsys.readouterr().out

    tag_map = json.loads((tmp_path / "config" / "unopush" / "tags.json").read_text())
    by_object = {t["object"]: t for t in tag_map["tags"]}
    shipped = {t["object"] for t in read_tag_map(shipped_tag_map_path())["tags"]}
    assert shipped < set(by_object)  # seeded from the shipped map
    assert by_object["MyBox"] == {"id": 17, "object": "MyBox", "size_m": 0.04, "height_m": pytest.approx(0.038),
                                  "offset_xy_m": [0.05, 0.0], "yaw_rad": 0.0}

    png = tmp_path / "tag36h11-17-MyBox-40mm.png"
    assert str(png) in out and "black square 40.0 mm" in out and "50.0 mm" in out  # the plate: 10/8 of it
    assert "black square 40.0 mm" in png.with_suffix(".txt").read_text()
    tag_id, side_px = _decode(png)
    assert tag_id == 17
    assert side_px / _pixels_per_metre(png) == pytest.approx(0.04, abs=0.0002)  # within a pixel at ~600 dpi
    assert str(spec) in out


def test_add_again_updates_the_entry_and_another_object_may_not_take_its_id(tmp_path):
    tags = tmp_path / "tags.json"
    first = _write_spec(tmp_path, tag={"id": 17, "size_m": 0.04})
    onboarding.onboard(first, tags, tmp_path / "t.png")
    lines = onboarding.onboard(_write_spec(tmp_path, tag={"id": 18, "size_m": 0.05}), tags, tmp_path / "t.png")
    assert "updated" in lines[0]
    entries = [t for t in json.loads(tags.read_text())["tags"] if t["object"] == "MyBox"]
    assert [t["id"] for t in entries] == [18]
    with pytest.raises(ConfigError, match="already on object 'X'"):
        onboarding.onboard(_write_spec(tmp_path, name="Other", tag={"id": 0, "size_m": 0.05}), tags, None)


def test_a_tag_whose_white_border_overhangs_its_face_is_refused(tmp_path, capsys):
    # 80 mm black square on the 89 mm wide box: the spec accepts it, but with its border it is 100 mm
    spec = _write_spec(tmp_path, tag={"id": 17, "size_m": 0.08})
    specs.load_spec_file(spec)
    tags = tmp_path / "tags.json"
    with pytest.raises(SpecError, match="100.0 mm") as exc:
        onboarding.onboard(spec, tags, tmp_path / "t.png")
    assert exc.value.field == "tag"
    assert not tags.exists() and not (tmp_path / "t.png").exists()
    assert cli_main(["objects", "add", str(spec), "--tags", str(tags)]) == 1
    assert "does not fit" in capsys.readouterr().err


def test_relative_mesh_paths_resolve_against_the_spec_folder(tmp_path, monkeypatch):
    folder = tmp_path / "prism"
    folder.mkdir()
    _prism_file(folder)
    spec = _write_spec(folder, name="Prism", parts=[{"kind": "mesh", "file": "prism.obj",
                                                     "size_m": [0.16, 0.14, 0.04], "offset_m": [0.0, 0.0, 0.02]}],
                       com_offset_m=[-0.0267, -0.0233, 0.02], pressure={"kind": "uniform"},
                       tag={"id": 20, "size_m": 0.03, "offset_xy_m": [-0.05, -0.04]})
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    tags = tmp_path / "tags.json"
    assert spec == tmp_path / "prism" / "Prism.json"
    assert cli_main(["objects", "add", "../prism/Prism.json", "--tags", str(tags), "--out-tag", "prism-tag.png"]) == 0
    assert (elsewhere / "prism-tag.png").is_file()
    assert any(t["object"] == "Prism" and t["id"] == 20 for t in json.loads(tags.read_text())["tags"])
