"""The robot contract's shared Zenoh server against a real router: a client's lease, commands and
release reach the backend's queue through the guard; lease loss drops only that client's commands."""

from __future__ import annotations

import time

import pytest
from unopush.core.workspace import Workspace
from unopush.endpoint.contract_server import RobotContractServer
from unopush.endpoint.guard import GuardLimits
from unopush.protocol import ComponentStatus, EeCommand, EeCommandReply, Keys, LeaseReply, LeaseRequest, decode
from unopush.transport.session import open_session

pytestmark = pytest.mark.integration

STATUS = ComponentStatus(component="endpoint", state="ready", version="t", pid=1, uptime_s=0.0).to_bytes()


@pytest.fixture
def served(zenoh_config, keys):
    server_session = open_session(zenoh_config)
    server = RobotContractServer(keys, GuardLimits(workspace=Workspace.rectangle((-0.2, 0.2), (-0.3, 0.3))),
                                 lambda: STATUS)
    entities = server.declare(server_session)
    alive = server.declare_alive(server_session)
    time.sleep(0.3)
    yield server
    del entities, alive
    server_session.close()


def ask(session, key: str, payload: bytes) -> bytes:
    replies = [r.ok.payload.to_bytes() for r in session.get(key, payload=payload, timeout=2.0) if r.ok is not None]
    assert len(replies) == 1, key
    return replies[0]


def test_lease_commands_and_status_reach_the_backend(served, session, keys: Keys):
    token = session.liveliness().declare_token(keys.lease_token("svc"))
    lease = decode(LeaseReply, ask(session, keys.lease_acquire, LeaseRequest(client_id="svc").to_bytes()))
    assert lease.granted and lease.lease
    cmd = EeCommand(seq=1, client_id="svc", lease=lease.lease, kind="path", points=[[0.0, 0.0]], speed_mps=0.05)
    assert decode(EeCommandReply, ask(session, keys.ee_cmd, cmd.to_bytes())).accepted
    forged = EeCommand(seq=2, client_id="svc", kind="stop")
    assert decode(EeCommandReply, ask(session, keys.ee_cmd, forged.to_bytes())).reason == "not the holder"
    assert [c.seq for c in served.take_commands()] == [1] and served.take_commands() == []
    assert ask(session, keys.status("endpoint"), b"") == STATUS
    cmd2 = EeCommand(seq=3, client_id="svc", lease=lease.lease, kind="stop")
    assert decode(EeCommandReply, ask(session, keys.ee_cmd, cmd2.to_bytes())).accepted
    served.drop_commands_of({"other"})
    assert [c.seq for c in served.take_commands()] == [3]  # another client's loss keeps these
    released = LeaseRequest(client_id="svc", lease=lease.lease).to_bytes()
    assert decode(LeaseReply, ask(session, keys.lease_release, released)).reason == "released"
    assert served.guard.take_lease_lost() == {"svc"}
    token.undeclare()


def test_the_endpoint_is_alive_while_served(served, session, keys: Keys):
    alive = [str(r.ok.key_expr) for r in session.liveliness().get(keys.alive("endpoint"), timeout=2.0) if r.ok]
    assert alive == [keys.alive("endpoint")]
