"""Object specs: built-ins parse, invalid specs name the field, deploy/tags.json agrees."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from unopush.errors import SpecError
from unopush_sim import spec as specs

REPO = Path(__file__).resolve().parents[2]
EXPECTED_TAGS = {"X": 0, "A": 1, "B": 2, "C": 3, "D": 4}


def test_builtins_parse_with_expected_tags():
    assert specs.builtin_names() == sorted(EXPECTED_TAGS)
    for name, tag in EXPECTED_TAGS.items():
        s = specs.load_builtin(name)
        assert s.tag.id == tag
        assert s.tag.size_m >= 0.04
        assert abs(s.support_w.sum() - 1) < 1e-12
        # the pressure centre is the centre of mass
        np.testing.assert_allclose(s.support_w @ s.support_xy, s.com_offset_m[:2], atol=1e-9)


def test_windex_has_an_offset_centre_of_mass():
    c = specs.load_builtin("C")
    assert np.linalg.norm(c.com_offset_m[:2]) > 0.005
    assert c.support_w.max() / c.support_w.min() > 2


@pytest.mark.parametrize(("mutate", "field"), [
    (lambda d: d["parts"][0].__setitem__("size_m", [0.1, -1, 0.2]), "parts[0].size_m"),
    (lambda d: d["parts"].append({"kind": "box", "size_m": [1, 2], "offset_m": [0, 0, 0.5]}), "parts[1].size_m"),
    (lambda d: d["parts"][0].__setitem__("kind", "sphere"), "parts[0].kind"),
    (lambda d: d.__setitem__("mass_kg", 0), "mass_kg"),
    (lambda d: d["friction"].__setitem__("table_mu", "high"), "friction.table_mu"),
    (lambda d: d["friction"].__setitem__("bogus", 1), "friction.bogus"),
    (lambda d: d["tag"].__setitem__("id", 9999), "tag.id"),
    (lambda d: d.__setitem__("com_offset_m", [0.09, 0, 0.03]), "com_offset_m"),
    (lambda d: d.__setitem__("patches", [{"x": [0.1, 0.0], "y": [0, 1], "mu": 0.2}]), "patches[0].x"),
    (lambda d: d.__setitem__("colour", 1), "colour"),
])
def test_invalid_spec_names_the_field(mutate, field):
    data = copy.deepcopy(specs.builtin_spec_data("X"))
    mutate(data)
    with pytest.raises(SpecError) as exc:
        specs.parse_spec(data)
    assert exc.value.field == field
    assert str(exc.value).startswith(field + ":")


def test_spec_file_errors(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(SpecError) as exc:
        specs.load_spec_file(bad)
    assert exc.value.field == "file"
    with pytest.raises(SpecError) as exc:
        specs.resolve("NOPE")
    assert exc.value.field == "object"


def test_patches_and_points_pressure():
    data = copy.deepcopy(specs.builtin_spec_data("D"))
    data["patches"] = [{"x": [0.0, 0.1], "y": [-0.1, 0.1], "mu": 0.1}]
    data["pressure"] = {"kind": "points", "points": [[0.05, 0, 1], [-0.05, 0, 3]]}
    s = specs.parse_spec(data)
    assert s.patches[0].mu == 0.1
    np.testing.assert_allclose(s.support_w, [0.25, 0.75])


def test_tags_json_agrees_with_builtin_specs():
    doc = json.loads((REPO / "deploy" / "tags.json").read_text())
    assert doc["schema"] == 1 and doc["family"] == "tag36h11"
    by_obj = {t["object"]: t for t in doc["tags"]}
    assert set(by_obj) == set(EXPECTED_TAGS)
    for name in EXPECTED_TAGS:
        s = specs.load_builtin(name)
        t = by_obj[name]
        assert t["id"] == s.tag.id
        assert t["size_m"] == pytest.approx(s.tag.size_m)
        assert t["height_m"] == pytest.approx(s.tag_height_m)
        assert t["offset_xy_m"] == pytest.approx(list(s.tag.offset_xy_m))
        assert t["yaw_rad"] == pytest.approx(s.tag.yaw_rad)
