"""Goals with the analytic model: the ``models`` variant's validation and the model phase building it
for the goal's execution and the endpoint's pusher."""

from __future__ import annotations

import json
from types import SimpleNamespace

import pytest
from unopush import protocol as p
from unopush.core.workspace import Workspace
from unopush.errors import ModelError, ProtocolError
from unopush.service.config import ServiceConfig
from unopush.service.goal_config import goal_controller
from unopush.service.models_phase import analytic_models
from unopush_sim.spec import builtin_spec_data


def goal(models, reference=None) -> p.Goal:
    return p.decode(p.Goal, json.dumps({"schema": 1, "goal_id": "g1", "models": models,
                                        "reference": reference or {"kind": "circle", "radius_m": 0.15}}))


def endpoint(radius_m: float) -> SimpleNamespace:
    ws = Workspace.rectangle((-0.3, 0.3), (-0.3, 0.3))
    info = p.EndpointInfo(kind="sim", mode="lockstep", workspace=p.WorkspaceRegion.from_workspace(ws),
                          push_height_m=0.02, pusher_radius_m=radius_m, speed_limit_mps=0.1, max_path_length_m=20.0,
                          retract_m=0.1, command_timeout_s=0.5)
    return SimpleNamespace(info=info)


def test_an_analytic_source_round_trips_and_the_default_stays_learn():
    g = goal({"source": "analytic", "spec": builtin_spec_data("D")})
    assert isinstance(g.models, p.AnalyticModelSource) and g.models.spec["name"] == "D"
    assert p.decode(p.Goal, g.to_bytes()) == g
    default = p.decode(p.Goal, json.dumps({"schema": 1, "goal_id": "g2", "reference": None,
                                           "models": {"source": "learn", "save_as": "m"}}))
    assert default.models == p.ModelSource(source="learn", save_as="m")


@pytest.mark.parametrize("models, field", [
    ({"source": "analytic"}, "models.analytic.spec"),
    ({"source": "analytic", "spec": {}}, "models.analytic.spec"),
    ({"source": "analytic", "spec": [1]}, "models.analytic.spec"),
    ({"source": "analytic", "spec": {"name": "x"}, "pushes": 10}, "models.analytic.pushes"),
    ({"source": "oracle"}, "models"),
])
def test_bad_analytic_sources_are_refused_with_the_field(models, field):
    with pytest.raises(ProtocolError) as err:
        goal(models)
    assert err.value.field == field


def test_an_analytic_goal_needs_a_reference():
    with pytest.raises(ProtocolError, match="without a reference"):
        p.decode(p.Goal, json.dumps({"schema": 1, "goal_id": "g1", "reference": None,
                                     "models": {"source": "analytic", "spec": {"name": "x"}}}))


async def test_the_model_phase_builds_it_for_the_goal_and_the_endpoint():
    g = goal({"source": "analytic", "spec": builtin_spec_data("A")})
    controller = goal_controller(g, ServiceConfig(), None)
    model, name = await analytic_models(g.models, SimpleNamespace(endpoint=endpoint(0.012)), controller)
    assert name == "analytic:A" and model.metadata == {"source": "analytic", "object": "A"}
    geom = model.geometry
    assert geom.pusher_radius_m == 0.012
    assert geom.push_distance_m == controller.config.execution.push_distance_m
    assert geom.max_approach_m == controller.config.execution.max_approach_m
    unknown, _ = await analytic_models(g.models, SimpleNamespace(endpoint=SimpleNamespace(info=None)), controller)
    assert unknown.geometry.pusher_radius_m == 0.01  # the simulator's until the endpoint describes itself


async def test_a_bad_spec_aborts_with_its_field():
    g = goal({"source": "analytic", "spec": {"name": "bad", "parts": [], "mass_kg": 1.0}})
    with pytest.raises(ModelError, match=r"models\.spec\.parts"):
        await analytic_models(g.models, SimpleNamespace(endpoint=endpoint(0.01)), goal_controller(g, ServiceConfig(),
                                                                                                  None))
