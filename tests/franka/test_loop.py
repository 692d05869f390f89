"""The whole loop on the hardware path, in CI: the service (wall clock) drives the Franka bridge on
franky-sim through a short straight goal with the analytic model of the disc X. franky-sim simulates
the arm only, so object poses come from a TEST-ONLY scripted disc (tests/support/scripted_pose.py)
pushed kinematically by the reported tip. The goal must succeed, the disc must have been pushed by
the tip, and the bridge must have refused nothing, with the tip inside its workspace and never faster
than its speed limit."""

from __future__ import annotations

import math
import threading
import time

import pytest
from unopush.protocol import ComponentStatus, EeState, decode
from unopush.transport.aio import get_blocking
from unopush.transport.session import open_session
from unopush_sim.spec import builtin_spec_data

from tests.franka.conftest import PUSH_HEIGHT_M
from tests.service.stack import ServiceStack, goal
from tests.support.scripted_pose import ScriptedDisc

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]

OBJECT = "X"                  # a cylinder: radius 0.05 m, height 0.06 m (its analytic model needs no learning)
RADIUS_M, HEIGHT_M = 0.05, 0.06
START_XY = (-0.08, 0.0)       # table frame; the approach behind it (x ~ -0.15) is inside the workspace
LINE_M = 0.03                 # along +x, anchored at the object
PUSH_SPEED_MPS = 0.08         # faster than the 0.05 m/s default: the goal takes less wall time
GOAL_TIMEOUT_S = 90.0
# Speed in wall-clock time from the reported positions: franky-sim runs slower than real time, so the
# velocities it reports (robot time) exceed the wall-clock speed of the streamed targets (0.13-0.16 m/s
# reported at a 0.1 m/s limit, 0.09-0.10 m/s measured over 0.1 s). Windows of 0.1 s keep the jitter of
# the state stamps out; 10 % over the limit as in tests/franka/test_bridge.py.
SPEED_WINDOW_S = 0.1
SPEED_OVER_RTOL = 0.10
WORKSPACE_ATOL_M = 0.003


@pytest.fixture
def stack(bridge, mod_router, mod_keys, tmp_path):
    """The service stack's client helpers on the bridge's router (no sim, no sidecar: the bridge serves)."""
    stack = ServiceStack(tmp_path, lockstep=False)
    stack.endpoint, stack.keys = mod_router, mod_keys
    stack.session = open_session(stack.client_config())
    yield stack
    stack.stop()


def endpoint_status(stack: ServiceStack) -> ComponentStatus:
    replies = get_blocking(stack.session, stack.keys.status("endpoint"), None, 5.0)
    assert replies, "the bridge did not answer its status query"
    return decode(ComponentStatus, replies[0])


def wall_speeds(states: list[EeState], window_s: float) -> list[float]:
    """The tip's xy speed over each span of about ``window_s`` of state stamps (wall clock)."""
    speeds, first = [], 0
    for state in states:
        while state.stamp_s - states[first].stamp_s > window_s:
            first += 1
        span = state.stamp_s - states[first].stamp_s
        if span > 0.8 * window_s:
            a, b = states[first].position, state.position
            speeds.append(math.hypot(b[0] - a[0], b[1] - a[1]) / span)
    return speeds


class StateRecorder:
    def __init__(self, session, key: str):
        self.lock = threading.Lock()
        self.states: list[EeState] = []
        self.sub = session.declare_subscriber(key, self._on)

    def _on(self, sample) -> None:
        with self.lock:
            self.states.append(decode(EeState, sample.payload.to_bytes()))

    def close(self) -> None:
        self.sub.undeclare()


def test_the_service_pushes_a_disc_along_a_line_through_the_franka_bridge(stack, mod_router, mod_keys):
    started = time.monotonic()
    info = endpoint_status(stack).endpoint
    disc = ScriptedDisc(mod_router, mod_keys, START_XY, radius_m=RADIUS_M, pusher_radius_m=info.pusher_radius_m,
                        height_m=HEIGHT_M, object_name=OBJECT).start()
    recorder = StateRecorder(stack.session, mod_keys.ee_state)
    try:
        stack.start_service()
        stack.wait_ready(60)
        g = goal(reference={"kind": "waypoints", "points": [[0.0, 0.0], [LINE_M, 0.0]]}, anchor="object",
                 models={"source": "analytic", "spec": builtin_spec_data(OBJECT)}, speed_mps=PUSH_SPEED_MPS)
        reply = stack.send(g)
        assert reply["accepted"], reply
        result = stack.wait_result(g["goal_id"], GOAL_TIMEOUT_S)
        assert result.status == "succeeded", result.reason
        assert disc.contacts > 0 and disc.pose()[0] > START_XY[0] + LINE_M - 0.01, disc.pose()
        after = endpoint_status(stack)
        assert after.counters["commands"] > 0 and after.counters["refusals"] == 0, after.counters
        with recorder.lock:
            states = list(recorder.states)
        (x0, x1), (y0, y1) = info.workspace.to_workspace().bounds
        at_push_height = [s for s in states if s.position[2] < PUSH_HEIGHT_M + 0.005]
        assert at_push_height, "the tip never came down to push"
        for s in states:
            x, y, _ = s.position
            assert x0 - WORKSPACE_ATOL_M <= x <= x1 + WORKSPACE_ATOL_M and y0 - WORKSPACE_ATOL_M <= y <= y1 + \
                WORKSPACE_ATOL_M, s
        top_speed = max(wall_speeds(states, SPEED_WINDOW_S))
        assert top_speed <= info.speed_limit_mps * (1 + SPEED_OVER_RTOL), top_speed
    finally:
        recorder.close()
        disc.close()
        print(f"scripted disc at {disc.pose()}, {disc.contacts} contacts; {time.monotonic() - started:.1f} s")
