"""Seeded random object specs: deterministic files, every spec valid, within the limits, pushable."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from unopush_sim import random_objects as ro
from unopush_sim import spec as specs
from unopush_sim.physics_check import body_frame_push

SEED, COUNT = 11, 20


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("random_objects")
    assert ro.main(["--seed", str(SEED), "--count", str(COUNT), "--out", str(out)]) == 0
    return out


def _files(folder):
    return {f.name: f.read_bytes() for f in sorted(folder.iterdir())}


def test_same_seed_same_files_and_a_longer_run_keeps_the_first(written, tmp_path):
    again, longer, other = tmp_path / "again", tmp_path / "longer", tmp_path / "other"
    assert ro.main(["--seed", str(SEED), "--count", str(COUNT), "--out", str(again)]) == 0
    assert _files(again) == _files(written)
    ro.main(["--seed", str(SEED), "--count", str(COUNT + 3), "--out", str(longer)])
    assert {k: v for k, v in _files(longer).items() if k in _files(written)} == _files(written)
    ro.main(["--seed", str(SEED + 1), "--count", "1", "--out", str(other)])
    assert next(iter(_files(other).values())) != next(iter(_files(written).values()))


def test_every_spec_is_valid_and_within_the_limits(written):
    files = sorted(written.glob("*.json"))
    assert len(files) == COUNT and not list(written.glob(".*")), "no temporary file is left behind"
    kinds = set()
    for f in files:
        s = specs.load_spec_file(f)
        kinds.add(f.stem.rsplit("-", 1)[1])
        assert 0.1 <= s.mass_kg <= 1.5 and 0.15 <= s.friction.table_mu <= 0.6
        assert 0.035 <= s.height_m <= 0.10 and s.tag.size_m == 0.05
        span = s.support_xy.max(axis=0) - s.support_xy.min(axis=0)
        assert span.max() <= 0.20 and span.min() >= 0.05
        assert np.hypot(*s.com_offset_m[:2]) > 0, "the centre of mass is off the footprint's centroid"
        np.testing.assert_allclose(s.support_w @ s.support_xy, s.com_offset_m[:2], atol=1e-9)
        for part in s.parts:
            if part.kind == "mesh":
                assert part.mesh_file == str((written / f"{s.name}.obj").resolve())
        assert json.loads(f.read_text())["name"] == s.name
    assert kinds == set(ro.KINDS)


def test_the_aspect_ratios_of_the_boxes_span_one_to_three():
    ratios = []
    for k in range(0, 200, len(ro.KINDS)):  # every fifth object is a box
        size = ro.random_object(SEED, k).spec["parts"][0]["size_m"]
        ratios.append(size[0] / size[1])
    assert 1.0 <= min(ratios) < 1.2 and 2.7 < max(ratios) <= 3.0 + 1e-9


@pytest.mark.parametrize("index", range(len(ro.KINDS)))
def test_one_object_of_each_kind_loads_and_is_pushed(written, index):
    s = specs.load_spec_file(sorted(written.glob(f"*-{index:03d}-*.json"))[0])
    dx, dy, dth = body_frame_push(s, 0.3)
    assert all(math.isfinite(v) for v in (dx, dy, dth))
    assert math.hypot(dx, dy) > 0.01 or abs(dth) > 0.1, "a 10 cm push moves the object"


def test_bad_arguments_exit_with_usage(tmp_path, capsys):
    for argv in (["--count", "0", "--out", str(tmp_path)], ["--seed", "-1", "--out", str(tmp_path)], []):
        with pytest.raises(SystemExit) as exc:
            ro.main(argv)
        assert exc.value.code == 2
    assert "usage: unopush objects random" in capsys.readouterr().err
