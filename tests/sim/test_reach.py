"""The sim's default workspace is reachable by the simulated Panda (unopush bench reach's walk)."""

import itertools

import pytest
from unopush_sim.config import SceneConfig
from unopush_sim.reach import reaches
from unopush_sim.scene import Scene


@pytest.fixture(scope="module")
def scene():
    sc = Scene(SceneConfig())
    yield sc
    sc.close()


def test_workspace_corners_and_edges_are_reachable(scene):
    ws = scene.cfg.workspace
    xs, ys = (ws.x[0], sum(ws.x) / 2, ws.x[1]), (ws.y[0], 0.0, ws.y[1])
    missed = [(x, y) for x, y in itertools.product(xs, ys) if not reaches(scene, x, y)]
    assert not missed, missed


def test_points_beyond_the_reach_are_not(scene):
    assert not reaches(scene, 0.34, 0.3)  # beyond the arm's reach at the far corner
    assert not reaches(scene, -0.40, 0.0)  # too close to the base, straight ahead
