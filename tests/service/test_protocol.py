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


# -- decode limits: size and nesting bounded before parsing, strict types, bounded reasons -------------

def nested(depth: int) -> bytes:
    return b'{"schema": 1, "goal_id": "d1", "reference": null, "x": ' + b"[" * depth + b"]" * depth + b"}"


@pytest.mark.parametrize("depth", [p.MAX_JSON_DEPTH, 1000, 100_000])
def test_deep_nesting_is_refused_before_parsing(depth):
    with pytest.raises(ProtocolError) as err:
        p.decode(p.Goal, nested(depth))
    assert "nested" in str(err.value) and f"limit of {p.MAX_JSON_DEPTH}" in str(err.value)


def test_nesting_within_the_limit_reaches_validation():
    with pytest.raises(ProtocolError) as err:
        p.decode(p.Goal, nested(p.MAX_JSON_DEPTH - 2))
    assert err.value.field == "x"  # parsed, then refused as an unknown field


@pytest.mark.parametrize("raw, depth", [
    (b'{"a": "[[[[{{{{"}', 1),
    (b'{"a": "\\"[[[", "b": [[1]]}', 3),
    (b'"\\\\"', 0),
    (b'[["]"], {}]', 2),
    (b'"' + b'\\"' * 50_000, 0),  # an unterminated string of escapes: linear, no backtracking
])
def test_json_depth_ignores_brackets_inside_strings(raw, depth):
    assert p.json_depth(raw) == depth


def test_a_nested_dict_payload_is_bounded_too():
    obj: dict = {"schema": 1}
    inner = obj
    for _ in range(200):
        inner["x"] = {}
        inner = inner["x"]
    with pytest.raises(ProtocolError, match="nested"):
        p.decode(p.Goal, obj)


def goal_with(path: str, value) -> dict:
    g = {"schema": 1, "goal_id": "t1", "reference": {"kind": "circle", "radius_m": 0.15, "clockwise": False},
         "models": {"source": "learn", "pushes": 10}, "mpc": {"horizon": 20, "samples": 50, "seed": 0},
         "online_update": True, "speed_mps": 0.05, "max_duration_s": 600.0}
    *parents, leaf = path.split(".")
    node = g
    for key in parents:
        node = node[key]
    node[leaf] = value
    return g


@pytest.mark.parametrize("cls, message, field", [
    (p.Goal, goal_with("mpc.horizon", True), "mpc.horizon"),
    (p.Goal, goal_with("mpc.horizon", 20.0), "mpc.horizon"),
    (p.Goal, goal_with("mpc.horizon", "20"), "mpc.horizon"),
    (p.Goal, goal_with("mpc.samples", False), "mpc.samples"),
    (p.Goal, goal_with("mpc.seed", 1.0), "mpc.seed"),
    (p.Goal, goal_with("models.pushes", 10.0), "models.learn.pushes"),
    (p.Goal, goal_with("speed_mps", "0.05"), "speed_mps"),
    (p.Goal, goal_with("speed_mps", True), "speed_mps"),
    (p.Goal, goal_with("max_duration_s", "600"), "max_duration_s"),
    (p.Goal, goal_with("reference.radius_m", "0.15"), "reference.circle.radius_m"),
    (p.Goal, goal_with("reference.clockwise", 1), "reference.circle.clockwise"),
    (p.Goal, goal_with("online_update", "true"), "online_update"),
    (p.Goal, goal_with("schema", 1.0), "schema"),
    (p.Goal, goal_with("schema", True), "schema"),
    (p.EeCommand, {"schema": 1, "seq": True, "client_id": "c", "kind": "stop"}, "seq"),
    (p.EeCommand, {"schema": 1, "seq": "3", "client_id": "c", "kind": "stop"}, "seq"),
    (p.EeCommand, {"schema": 1, "seq": 3, "client_id": "c", "kind": "path", "points": [["0", 0]]}, "points"),
    (p.SimReset, {"schema": 1, "pose": [0, 0, "0"]}, "pose"),
    (p.SimReset, {"schema": 1, "seed": True}, "seed"),
    (p.ResultRequest, {"schema": 1, "goal_id": "g1", "wait": "yes"}, "wait"),
    (p.LeaseRequest, {"schema": 1, "client_id": 5}, "client_id"),
])
def test_wrong_types_are_refused_not_coerced(cls, message, field):
    for payload in (json.dumps(message).encode(), message):  # bytes off the wire, or a dict of a client
        with pytest.raises(ProtocolError) as err:
            p.decode(cls, payload)
        assert err.value.field is not None and err.value.field.startswith(field), err.value


def test_ints_still_widen_to_floats():
    g = p.decode(p.Goal, goal_with("max_duration_s", 600))
    assert g.max_duration_s == 600.0 and isinstance(g.max_duration_s, float)
    assert p.decode(p.SimReset, b'{"schema": 1, "pose": [0, 0, 0]}').pose == [0.0, 0.0, 0.0]


def test_an_echoed_value_is_cut_so_the_error_reply_is_valid():
    for bad in (goal_with("schema", "v" * 5000), {**goal_with("schema", 1), "k" * 5000: 1}):
        with pytest.raises(ProtocolError) as err:
            p.decode(p.Goal, json.dumps(bad).encode())
        assert len(str(err.value)) <= p.MAX_REASON_CHARS + p.MAX_ECHO_CHARS + 2
        reply = p.GoalReply(goal_id="?", accepted=False, code="invalid", reason=str(err.value))
        assert p.decode(p.GoalReply, reply.to_bytes()) == reply


@pytest.mark.parametrize("goal_id", [".", "..", "---", "-a", "_a", "a.b", "a/b", "a b", "", "x" * 65, "é"])
def test_goal_ids_that_could_be_path_components_or_odd_keys_are_refused(goal_id):
    with pytest.raises(ProtocolError) as err:
        p.decode(p.Goal, goal_with("goal_id", goal_id))
    assert err.value.field == "goal_id"
    with pytest.raises(ProtocolError):
        p.decode(p.ResultRequest, {"schema": 1, "goal_id": goal_id})


@pytest.mark.parametrize("goal_id", ["g1", "G-2024_01", "study-1a2b3c4d", "g20240101-120000-abcdef", "x" * 64])
def test_ordinary_goal_ids_are_accepted(goal_id):
    assert p.decode(p.Goal, goal_with("goal_id", goal_id)).goal_id == goal_id


@pytest.mark.parametrize("seed, ok", [(-1, False), (-(2**70), False), (0, True), (2**64 - 1, True), (2**64, False)])
def test_seeds_are_those_numpy_takes(seed, ok):
    if ok:
        assert p.decode(p.Goal, goal_with("mpc.seed", seed)).mpc.seed == seed
    else:
        with pytest.raises(ProtocolError) as err:
            p.decode(p.Goal, goal_with("mpc.seed", seed))
        assert err.value.field == "mpc.seed"
