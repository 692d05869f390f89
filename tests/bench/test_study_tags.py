"""The tag map of a study with perception (bench/study_tags.py): the default map plus the tags of the
spec files pushed, so the sidecar sees generated objects."""

from __future__ import annotations

import json
import subprocess

import pytest
from unopush.bench.study_tags import study_tag_map
from unopush.errors import ConfigError
from unopush.tagmap import read_tag_map, shipped_tag_map_path

from tests.support.processes import BIN


@pytest.fixture(scope="module")
def specs(tmp_path_factory):
    out = tmp_path_factory.mktemp("objects")
    made = subprocess.run([str(BIN / "unopush"), "objects", "random", "--seed", "11", "--count", "2",
                           "--out", str(out)], capture_output=True, text=True, timeout=60)
    assert made.returncode == 0, made.stderr
    return sorted(out.glob("*.json"))


def test_built_in_objects_need_no_map(tmp_path):
    assert study_tag_map(["A", "B"], tmp_path) is None
    assert not (tmp_path / "tags.json").exists()


def test_the_map_adds_each_spec_tag_to_the_default_map(tmp_path, specs, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))  # no user map: the shipped one is the default
    path = study_tag_map(["A", *map(str, specs)], tmp_path / "study")
    doc = read_tag_map(path)
    shipped = read_tag_map(shipped_tag_map_path())["tags"]
    by_object = {t["object"]: t for t in doc["tags"]}
    assert all(by_object[t["object"]] == t for t in shipped)  # the built-ins unchanged
    for spec_file in specs:
        spec = json.loads(spec_file.read_text())
        entry = by_object[spec["name"]]
        assert entry["id"] == spec["tag"]["id"] and entry["size_m"] == spec["tag"]["size_m"]
        assert entry["offset_xy_m"] == spec["tag"]["offset_xy_m"]
    assert len(doc["tags"]) == len(shipped) + len(specs)


def test_a_spec_whose_tag_id_is_taken_is_refused(tmp_path, specs, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    spec = json.loads(specs[0].read_text())
    spec["tag"]["id"] = read_tag_map(shipped_tag_map_path())["tags"][1]["id"]  # a built-in's id
    clash = tmp_path / "clash.json"
    clash.write_text(json.dumps(spec))
    with pytest.raises(ConfigError, match="already on object"):
        study_tag_map([str(clash)], tmp_path / "study")
