"""The sim's workspaces are reachable by the simulated Panda (unopush bench reach's walk): every vertex
and edge midpoint of the default reach polygon and of the rectangle option, at push and retract height."""

import numpy as np
import pytest
from unopush_sim.config import REACH_WORKSPACE, RECTANGLE_WORKSPACE, SceneConfig
from unopush_sim.reach import reaches
from unopush_sim.scene import Scene


@pytest.fixture(scope="module")
def scene():
    sc = Scene(SceneConfig())
    yield sc
    sc.close()


def _vertices_and_midpoints(ws) -> list[tuple[float, float]]:
    vs = np.asarray(ws.vertices)
    mids = (vs + np.roll(vs, -1, axis=0)) / 2
    return [tuple(map(float, p)) for p in np.concatenate([vs, mids])]


def test_the_default_is_the_reach_polygon():
    assert SceneConfig().workspace == REACH_WORKSPACE and not REACH_WORKSPACE.is_rectangle
    assert REACH_WORKSPACE.x == (-0.22, 0.25) and REACH_WORKSPACE.y == (-0.30, 0.30)


@pytest.mark.parametrize("workspace", [REACH_WORKSPACE, RECTANGLE_WORKSPACE], ids=["reach", "rectangle"])
def test_vertices_and_edge_midpoints_are_reachable(scene, workspace):
    missed = [p for p in _vertices_and_midpoints(workspace) if not reaches(scene, *p)]
    assert not missed, missed


def test_points_beyond_the_reach_are_not(scene):
    assert not reaches(scene, 0.34, 0.3)  # beyond the arm's reach at the far corner
    assert not reaches(scene, -0.40, 0.0)  # too close to the base, straight ahead
    assert not reaches(scene, 0.30, 0.0)  # 5 cm beyond the polygon's +x edge


@pytest.mark.parametrize("point, reason", [
    ((0.24, 0.0), None),                        # beyond the former rectangle (x <= 0.18), inside the reach
    ((0.24, 0.28), "outside workspace"),        # within the polygon's bounds, beyond its slanted edge
    ((0.20, -0.29), "outside workspace"),       # the same at the -y corner
    ((0.26, 0.0), "outside workspace on x"),
])
def test_the_guard_refuses_points_outside_the_polygon(point, reason):
    from unopush.endpoint import outside_reason

    assert outside_reason(REACH_WORKSPACE, *point) == reason
