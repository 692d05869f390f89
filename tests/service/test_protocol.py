"""The contract module refuses bad messages with a named field and round-trips good ones."""

from __future__ import annotations

import json

import pytest
from unopush import protocol as p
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
