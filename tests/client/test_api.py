"""The Python client (unopush.client.api) against the real stack: router, lockstep sim (true poses, no
camera) and service. It learns, lists models, tracks with typed results and feedback, reports
rejections and cancels as errors of unopush.errors, and reads its connection from the environment."""

from __future__ import annotations

import pytest
from unopush.client.api import UnoPushClient
from unopush.errors import GoalNotActive, GoalRejected, NoAnswer, TransportError
from unopush.protocol import TERMINAL_STATES, ComponentStatus, GoalFeedback, GoalResult, WaypointsRef
from unopush.transport.session import free_tcp_port

from tests.service.stack import ServiceStack

pytestmark = pytest.mark.integration

LEARN_PUSHES = 10
LEARN_TIMEOUT_S = 300.0
# a short straight push anchored at the object: seconds, not minutes, with a model of 10 pushes
SHORT_LINE = WaypointsRef(points=[[0.0, 0.0], [0.03, 0.0], [0.06, 0.0]])


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    s = ServiceStack(tmp_path_factory.mktemp("api")).start()
    yield s
    s.stop()


@pytest.fixture
def client(stack):
    with UnoPushClient(stack.endpoint, prefix=stack.keys.prefix, environ={}) as c:
        yield c


@pytest.fixture(scope="module")
def learned(stack):
    with UnoPushClient(stack.endpoint, prefix=stack.keys.prefix, environ={}) as c:
        seen: list[GoalFeedback] = []
        result = c.learn("api-x", pushes=LEARN_PUSHES, on_feedback=seen.append, timeout_s=LEARN_TIMEOUT_S)
    assert isinstance(result, GoalResult) and result.status == "succeeded", result
    assert seen and {f.state for f in seen} == {"exploring"} and seen[-1].pushes == LEARN_PUSHES
    return "api-x"


def test_status_is_typed_per_component(client):
    status = client.status()
    assert {"service", "endpoint"} <= set(status)
    assert all(isinstance(s, ComponentStatus) for s in status.values())
    assert status["service"].detail["clock"] == "lockstep"


def test_learn_then_track_with_feedback_and_a_typed_result(stack, client, learned):
    assert learned in [m.name for m in client.models()]
    assert client.model(learned).summary.pushes == LEARN_PUSHES
    stack.reset()
    seen: list[GoalFeedback] = []
    result = client.track(SHORT_LINE, model=learned, anchor="object", on_feedback=seen.append, timeout_s=300.0)
    assert result.status == "succeeded", result
    assert result.mae_mm is not None and result.steps > 0
    assert seen and all(f.goal_id == result.goal_id for f in seen) and seen[-1].state == "tracking"


def test_a_refused_goal_raises_goal_rejected_with_the_service_code(client):
    with pytest.raises(GoalRejected) as exc:
        client.track(SHORT_LINE, model="no-such-model")
    assert exc.value.code == "unknown_model"


def test_submit_wait_and_cancel_through_a_handle(client):
    handle = client.submit({"schema": 1, "goal_id": "api-cancel", "reference": None,
                            "models": {"source": "learn", "pushes": LEARN_PUSHES, "save_as": "never"}})
    assert client.cancel("api-cancel") == ["api-cancel"]
    result = handle.wait(30.0)
    assert result.status == "canceled" and result.status in TERMINAL_STATES
    with pytest.raises(GoalNotActive):
        client.cancel("api-cancel")
    assert client.result("api-cancel") == result


def test_the_environment_names_the_router_and_the_prefix(stack):
    env = {"UNOPUSH_CONNECT": stack.endpoint, "UNOPUSH_PREFIX": stack.keys.prefix}
    with UnoPushClient(environ=env) as c:
        assert c.prefix == stack.keys.prefix and "service" in c.status()


def test_no_router_and_no_service_are_transport_errors(stack):
    with pytest.raises(TransportError):
        UnoPushClient(f"tcp/127.0.0.1:{free_tcp_port()}", environ={}).open()
    with UnoPushClient(stack.endpoint, prefix="uno/nobody", environ={}) as c, pytest.raises(NoAnswer):
        c.models()
