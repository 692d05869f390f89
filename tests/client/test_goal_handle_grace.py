"""GoalHandle and the service's liveliness token: a token that comes back within the grace (a link to
the router that dropped for a moment) keeps the goal; one gone past it loses the goal at once."""

from __future__ import annotations

import time
from types import SimpleNamespace

import pytest
import zenoh
from unopush.client.goal_handle import GoalHandle
from unopush.errors import GoalTimeout, TransportError
from unopush.protocol import Goal, Keys

GRACE_S = 0.3


@pytest.fixture
def handle(session, monkeypatch):
    monkeypatch.setattr("unopush.client.goal_handle.SERVICE_GONE_GRACE_S", GRACE_S)
    client = SimpleNamespace(keys=Keys("uno/grace"), session=session, query=lambda *a: [])
    goal = Goal.model_validate({"schema": 1, "goal_id": "g1", "reference": None,
                                "models": {"source": "learn", "save_as": "m"}})
    with GoalHandle(client, goal) as h:
        yield h


def test_a_token_gone_past_the_grace_ends_the_wait_with_transport_error(handle):
    handle._on_service_token(SimpleNamespace(kind=zenoh.SampleKind.DELETE))
    started = time.monotonic()
    with pytest.raises(TransportError, match="went away"):
        handle.wait(timeout_s=5.0)
    assert GRACE_S <= time.monotonic() - started < 2.0


def test_a_token_back_within_the_grace_keeps_waiting(handle):
    handle._on_service_token(SimpleNamespace(kind=zenoh.SampleKind.DELETE))
    handle._on_service_token(SimpleNamespace(kind=zenoh.SampleKind.PUT))
    with pytest.raises(GoalTimeout):
        handle.wait(timeout_s=2 * GRACE_S + 0.5)
    assert not handle.service_gone.is_set()
