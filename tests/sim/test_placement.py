"""Where a reset may put an object: origin in the workspace, whole object on the table, one turn of heading."""

from __future__ import annotations

import math

import pytest
from unopush.endpoint import DEFAULT_WORKSPACE
from unopush_sim import spec as specs
from unopush_sim.config import SceneConfig
from unopush_sim.placement import object_radius_m, placement_reason, table_bounds

SCENE = SceneConfig()


@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (-0.22, -0.30, 2 * math.pi), (0.18, 0.30, -1.0),
                                  (-0.02, -0.15, 0.0)])
def test_poses_in_the_workspace_are_accepted(pose):
    assert placement_reason(specs.load_builtin("X"), pose, DEFAULT_WORKSPACE, SCENE) is None


@pytest.mark.parametrize("pose, needle", [
    ((5.0, 5.0, 0.0), "outside workspace on x"),
    ((0.0, 0.31, 0.0), "outside workspace on y"),
    ((1e300, 0.0, 0.0), "outside workspace on x"),
    ((0.0, 0.0, 1e300), "theta"),
    ((0.0, 0.0, 7.0), "theta"),
    ((float("nan"), 0.0, 0.0), "finite"),
])
def test_poses_off_the_workspace_are_refused_with_the_field(pose, needle):
    why = placement_reason(specs.load_builtin("X"), pose, DEFAULT_WORKSPACE, SCENE)
    assert why is not None and why.startswith("pose: ") and needle in why


def test_an_object_that_would_hang_over_the_table_is_refused():
    data = specs.builtin_spec_data("X")
    big = specs.parse_spec({**data, "parts": [{"kind": "box", "size_m": [0.8, 0.8, 0.05],
                                               "offset_m": [0, 0, 0.025]}]})
    (_, _), (_, y1) = table_bounds(SCENE)
    assert object_radius_m(big) > y1 - 0.30  # the workspace's y edge is too close to the table's
    assert "table's edge" in placement_reason(big, (0.0, 0.30, 0.0), DEFAULT_WORKSPACE, SCENE)
    assert placement_reason(big, (-0.1, 0.0, 0.0), DEFAULT_WORKSPACE, SCENE) is None
