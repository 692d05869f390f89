"""The deployment router config (deploy/router.json5) loads, authenticates and enforces its ACL:
operators may send goals but not command the robot; the service may."""

from __future__ import annotations

import time

import pytest
from unopush.errors import TransportError
from unopush.transport.session import ZenohConfig, free_tcp_port, open_router, open_session

from tests.support.deploy import secured_router_config

USERS = {"service": "s3", "endpoint": "e3", "perception": "p3", "operator": "o3"}


@pytest.fixture
def secured_router(tmp_path):
    config = secured_router_config(tmp_path, USERS)
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    router = open_router(endpoint, str(config))
    yield endpoint
    router.close()


def client(endpoint: str, user: str, password: str | None = None):
    return open_session(ZenohConfig(connect=endpoint, user=user, password=password or USERS[user]))


def test_wrong_password_is_refused(secured_router):
    with pytest.raises(TransportError):
        client(secured_router, "operator", "wrong")


def test_operator_cannot_command_the_robot_but_the_service_can(secured_router):
    endpoint = client(secured_router, "endpoint")
    operator = client(secured_router, "operator")
    service = client(secured_router, "service")
    try:
        endpoint.declare_queryable("uno/panda/ee/cmd", lambda q: q.reply(q.key_expr, b"ok"))
        time.sleep(0.3)
        by_operator = [r for r in operator.get("uno/panda/ee/cmd", payload=b"{}", timeout=1.0) if r.ok]
        by_service = [r for r in service.get("uno/panda/ee/cmd", payload=b"{}", timeout=1.0) if r.ok]
        assert by_operator == []
        assert [r.ok.payload.to_bytes() for r in by_service] == [b"ok"]
    finally:
        for s in (endpoint, operator, service):
            s.close()
