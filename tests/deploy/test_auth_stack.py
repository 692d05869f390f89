"""The sim stack as deployed, authentication on: a router started by `unopush router` with the shipped
deploy/router.json5 (patched only for a free loopback port and a temporary users file), and the sim,
the C++ perception sidecar and the service, each logging in with the credentials of its own example
environment file (deploy/env/<unit>.env) through the shipped deploy/zenoh-client.json5. The test
itself is an operator (router-users.example). A short straight goal with the analytic model must
succeed on poses from perception."""

from __future__ import annotations

import json
import time
from dataclasses import replace

import pytest
from unopush.bench.perception import BINARY as PERCEPTION_BINARY
from unopush.errors import TransportError
from unopush.transport.aio import get_blocking
from unopush.transport.session import ZenohConfig, open_session
from unopush_sim.spec import builtin_spec_data

from tests.service.stack import ServiceStack, goal
from tests.support.deploy import DEPLOY, client_config, read_env, router_users, secured_router_config
from tests.support.processes import ManagedProcess, unopush

pytestmark = [pytest.mark.integration, pytest.mark.timeout(240),
              pytest.mark.skipif(not PERCEPTION_BINARY.exists(), reason="uno-perception not built (make cpp)")]

# the Zenoh variables of a unit's environment file; the prefix is the test's own (--prefix)
CREDENTIALS = ("UNOPUSH_ZENOH_USER", "UNOPUSH_ZENOH_PASSWORD")
LINE_M = 0.04   # a short straight push along +x from where the object stands


class AuthStack(ServiceStack):
    """ServiceStack with the router of deploy/ and every process logging in as its unit does."""

    def __init__(self, tmp):
        super().__init__(tmp, perception=True)
        self.zenoh_file = client_config(tmp, self.endpoint)
        self.users = {}
        for unit in ("sim", "perception", "service"):
            env = read_env(DEPLOY / "env" / f"{unit}.env")
            self.process_env[unit] = {k: env[k] for k in CREDENTIALS}
            self.users[env["UNOPUSH_ZENOH_USER"]] = env["UNOPUSH_ZENOH_PASSWORD"]
        self.users["operator"] = router_users()["operator"]

    @property
    def common(self) -> list[str]:
        return ["--zenoh-config", str(self.zenoh_file), "--prefix", self.keys.prefix]

    def start_router(self) -> None:
        config = secured_router_config(self.tmp, self.users)
        self.router = unopush("router", "--zenoh-config", str(config), "--listen", self.endpoint,
                              name="router", ready_timeout_s=30).start()

    def stop_router(self) -> None:
        if isinstance(self.router, ManagedProcess):
            self.router.stop()

    def client_config(self) -> ZenohConfig:
        return ZenohConfig(config_file=str(self.zenoh_file), user="operator", password=self.users["operator"])


def test_a_goal_completes_on_the_stack_with_authentication_on(tmp_path):
    started = time.monotonic()
    stack = AuthStack(tmp_path)
    try:
        stack.start()
        with pytest.raises(TransportError):  # authentication is on: a wrong password is refused
            open_session(replace(stack.client_config(), password="wrong"))
        status = stack.status("perception")
        assert status and status["state"] == "running", status  # the sidecar logged in and sees frames
        # the operator's `unopush status` query (status/*) is answered by each component on its own key
        answered = {json.loads(raw)["component"] for raw in get_blocking(stack.session, stack.keys.status_all)}
        assert answered == {"endpoint", "perception", "service"}, answered
        g = goal(reference={"kind": "waypoints", "points": [[0.0, 0.0], [LINE_M, 0.0]]}, anchor="object",
                 models={"source": "analytic", "spec": builtin_spec_data(stack.object_name)})
        reply = stack.send(g)
        assert reply["accepted"], reply
        result = stack.wait_result(g["goal_id"], 120)
        assert result.status == "succeeded", result.reason
        assert result.pose_source == "perception"
    finally:
        stack.stop()
        print(f"auth stack: {time.monotonic() - started:.1f} s wall")
