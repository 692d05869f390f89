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
    assert c.support_w.max() > 1.8 * c.support_w.mean()
    assert (c.support_w == 0).any(), "the corner opposite the centre of mass lifts off"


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


def _box_spec(**over):
    data = copy.deepcopy(specs.builtin_spec_data("D"))  # 0.175 x 0.089 x 0.038 box
    data.update(over)
    return data


def test_old_grid_field_points_to_the_spacing():
    with pytest.raises(SpecError) as exc:
        specs.parse_spec(_box_spec(pressure={"kind": "uniform", "grid": 7}))
    assert exc.value.field == "pressure.grid" and "spacing_m" in exc.value.reason


def test_support_points_cover_the_union_of_the_resting_parts_once():
    tee = _box_spec(parts=[{"kind": "box", "size_m": [0.16, 0.06, 0.04], "offset_m": [0, 0.03, 0.02]},
                           {"kind": "box", "size_m": [0.06, 0.12, 0.04], "offset_m": [0, -0.03, 0.02]}],
                    com_offset_m=[0.0, 0.0, 0.02], pressure={"kind": "uniform", "spacing_m": 0.005},
                    tag={"id": 4, "size_m": 0.05, "offset_xy_m": [0.0, 0.03]})
    s = specs.parse_spec(tee)
    area = 0.16 * 0.06 + 0.06 * 0.12 - 0.06 * 0.03  # the stem overlaps the bar by 0.06 x 0.03
    assert len(s.support_xy) * 0.005**2 == pytest.approx(area, rel=1e-9)


def test_com_pressure_accepts_any_centre_inside_the_footprint_hull():
    far = [0.08, -0.04, 0.02]  # 7.5 mm and 4.5 mm from the edges: the linear pressure would go negative
    s = specs.parse_spec(_box_spec(com_offset_m=far, pressure={"kind": "com"}))
    assert (s.support_w >= 0).all() and (s.support_w == 0).any()
    np.testing.assert_allclose(s.support_w @ s.support_xy, far[:2], atol=1e-9)
    # an L: the centre of mass in its notch lies inside its convex hull, so it is accepted
    ell = _box_spec(parts=[{"kind": "box", "size_m": [0.16, 0.06, 0.04], "offset_m": [0, -0.05, 0.02]},
                           {"kind": "box", "size_m": [0.06, 0.1, 0.04], "offset_m": [-0.05, 0.03, 0.02]}],
                    com_offset_m=[0.0, 0.0, 0.02], pressure={"kind": "com"},
                    tag={"id": 4, "size_m": 0.05, "offset_xy_m": [-0.05, -0.05]})
    s = specs.parse_spec(ell)
    np.testing.assert_allclose(s.support_w @ s.support_xy, [0, 0], atol=1e-9)


@pytest.mark.parametrize(("com", "words"), [([0.1, 0.0, 0.02], "convex hull of the footprint"),
                                             ([0.0866, 0.0, 0.02], "half a support spacing")])
def test_com_outside_the_hull_is_refused_naming_the_field(com, words):
    with pytest.raises(SpecError) as exc:
        specs.parse_spec(_box_spec(com_offset_m=com, pressure={"kind": "com"}))
    assert exc.value.field == "com_offset_m" and words in exc.value.reason


def _prism_file(folder: Path, base=0.16, tip=0.14, height=0.04) -> Path:
    """A right-triangle prism centred on its bounding box: legs along x and y."""
    tri = [(-base / 2, -tip / 2), (base / 2, -tip / 2), (-base / 2, tip / 2)]
    lines = [f"v {x} {y} {z}" for z in (-height / 2, height / 2) for x, y in tri]
    lines += ["f 1 3 2", "f 4 5 6", "f 1 2 5 4", "f 2 3 6 5", "f 3 1 4 6"]
    path = folder / "prism.obj"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_mesh_footprint_is_its_bottom_face_not_its_bounding_box(tmp_path, monkeypatch):
    _prism_file(tmp_path)
    data = _box_spec(parts=[{"kind": "mesh", "file": "prism.obj", "size_m": [0.16, 0.14, 0.04],
                             "offset_m": [0.0, 0.0, 0.02]}],
                     com_offset_m=[-0.0267, -0.0233, 0.02], pressure={"kind": "uniform"},
                     tag={"id": 4, "size_m": 0.04, "offset_xy_m": [-0.05, -0.04]})
    f = tmp_path / "prism.json"
    f.write_text(json.dumps(data))
    monkeypatch.chdir(REPO)  # the mesh file is relative to the spec file, not to the working directory
    s = specs.load_spec_file(f)
    x, y = s.support_xy[:, 0] / 0.08, s.support_xy[:, 1] / 0.07
    assert (x + y <= 1e-9).all(), "every support point lies in the triangle"
    assert len(s.support_xy) * 0.005**2 == pytest.approx(0.5 * 0.16 * 0.14, rel=0.05)
    with pytest.raises(SpecError) as exc:
        specs.parse_spec(data)  # from the repo folder the relative file is not there
    assert exc.value.field == "parts[0].file"


def test_mesh_size_must_be_its_bounding_box(tmp_path):
    _prism_file(tmp_path)
    data = _box_spec(parts=[{"kind": "mesh", "file": "prism.obj", "size_m": [0.16, 0.16, 0.04],
                             "offset_m": [0.0, 0.0, 0.02]}], com_offset_m=[-0.02, -0.02, 0.02])
    with pytest.raises(SpecError) as exc:
        specs.parse_spec(data, base_dir=tmp_path)
    assert exc.value.field == "parts[0].size_m"


@pytest.mark.parametrize(("tag", "field"), [({"id": 4, "size_m": 0.05, "offset_xy_m": [0.0, 0.03]}, "tag"),
                                            ({"id": 4, "size_m": 0.1}, "tag"),
                                            ({"id": 4, "size_m": 0.05, "height_m": 0.05}, "tag.height_m")])
def test_tag_must_lie_on_the_top_face(tag, field):
    with pytest.raises(SpecError) as exc:
        specs.parse_spec(_box_spec(tag=tag))  # D's top face is 0.089 wide, at 0.038
    assert exc.value.field == field
