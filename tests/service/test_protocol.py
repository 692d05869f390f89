"""The contract module refuses bad messages with a named field and round-trips good ones."""

from __future__ import annotations

import json

import pytest
from unopush import protocol as p
from unopush.core.workspace import Workspace
from unopush.errors import ProtocolError


def goal(**over):
    base = {"schema": 1, "goal_id": "g1", "reference": {"kind": "circle", "radius_m": 0.15}}
    base.update(over)
    return json.dumps(base).encode()


def test_round_trip_keeps_every_field():
    g = p.decode(p.Goal, goal(mpc={"horizon": 5, "samples": 10, "seed": 3}))
    again = p.decode(p.Goal, g.to_bytes())
    assert again == g
    assert again.mpc.horizon == 5 and again.resolved_anchor() == "object"


@pytest.mark.parametrize("payload, field", [
    (goal(reference={"kind": "circle", "radius_m": float("nan")}), None),
    (goal(schema=2), "schema"),
    (goal(colour="red"), "colour"),
    (goal(reference={"kind": "spiral"}), "reference"),
    (goal(speed_mps=5.0), "speed_mps"),
    (b"", None),
    (b"[1, 2]", None),
    (b"x" * (p.MAX_MESSAGE_BYTES + 1), None),
])
def test_bad_goals_are_refused_with_a_reason(payload, field):
    with pytest.raises(ProtocolError) as err:
        p.decode(p.Goal, payload)
    assert str(err.value)
    if field is not None:
        assert err.value.field is not None and err.value.field.startswith(field)


def test_waypoint_goals_default_to_table_anchor():
    g = p.decode(p.Goal, goal(reference={"kind": "waypoints", "points": [[0, 0], [0.1, 0.0]]}))
    assert g.resolved_anchor() == "table"


def test_keys_live_under_the_prefix():
    k = p.Keys("uno/r2")
    assert k.goal_feedback("abc") == "uno/r2/goal/abc/feedback"
    assert k.camera_image("top") == "uno/r2/camera/top/image"


RECT = Workspace.rectangle((-0.22, 0.18), (-0.30, 0.30))


def endpoint_status(**over):
    info = {"kind": "sim", "mode": "lockstep", "workspace": p.WorkspaceRegion.from_workspace(RECT).to_dict(),
            "push_height_m": 0.02, "pusher_radius_m": 0.01, "speed_limit_mps": 0.1, "max_path_length_m": 20.0,
            "retract_m": 0.1, "command_timeout_s": 0.5, "tick_s": 0.05}
    info.update(over)
    return json.dumps({"schema": 1, "component": "endpoint", "state": "running", "version": "0", "pid": 1,
                       "uptime_s": 1.0, "detail": {"object": "X"}, "endpoint": info}).encode()


def test_the_endpoint_info_round_trips_its_workspace_exactly():
    st = p.decode(p.ComponentStatus, endpoint_status())
    region = st.endpoint.workspace
    assert region.to_dict() == {"kind": "polygon", "vertices": [[-0.22, -0.3], [0.18, -0.3], [0.18, 0.3], [-0.22, 0.3]],
                                "x": [-0.22, 0.18], "y": [-0.3, 0.3]}  # bounds too, for rectangle-only readers
    assert region.to_workspace() == RECT and region.to_workspace().is_rectangle
    assert p.decode(p.ComponentStatus, st.to_bytes()) == st
    tri = Workspace.polygon([(0.0, 0.0), (0.2, 0.0), (0.0, 0.2)])
    assert p.WorkspaceRegion.from_workspace(tri).to_workspace() == tri


def test_a_status_without_endpoint_info_is_still_valid():
    st = p.decode(p.ComponentStatus, b'{"schema": 1, "component": "service", "state": "idle", "version": "0", '
                                     b'"pid": 1, "uptime_s": 0}')
    assert st.endpoint is None


@pytest.mark.parametrize("over, field", [
    ({"kind": "ur5"}, "endpoint.kind"),
    ({"speed_limit_mps": 0.0}, "endpoint.speed_limit_mps"),
    ({"pusher_radius_m": float("inf")}, "endpoint.pusher_radius_m"),
    ({"command_timeout_s": -1.0}, "endpoint.command_timeout_s"),
    ({"colour": "red"}, "endpoint.colour"),
    ({"workspace": {"vertices": [[0, 0], [1, 0]], "x": [0, 1], "y": [0, 0]}}, "endpoint.workspace.vertices"),
    ({"workspace": {"vertices": [[0, 0], [1, 0], [0, "a"]], "x": [0, 1], "y": [0, 1]}}, "endpoint.workspace.vertices"),
    ({"workspace": {"vertices": [[0, 0], [0, 1], [1, 0]], "x": [0, 1], "y": [0, 1]}}, "endpoint.workspace"),
    ({"workspace": {"vertices": [[0, 0], [1, 0], [0, 1]], "x": [0, 2], "y": [0, 1]}}, "endpoint.workspace"),
    ({"workspace": {"vertices": [[0, 0], [1, 0], [0, 1]]}}, "endpoint.workspace.x"),
    ({"workspace": {"kind": "circle", "vertices": [[0, 0], [1, 0], [0, 1]], "x": [0, 1], "y": [0, 1]}},
     "endpoint.workspace.kind"),
])
def test_bad_endpoint_info_is_refused_with_the_field(over, field):
    with pytest.raises(ProtocolError) as err:
        p.decode(p.ComponentStatus, endpoint_status(**over).replace(b"Infinity", b"1e999"))
    assert err.value.field is not None and err.value.field.startswith(field), err.value
