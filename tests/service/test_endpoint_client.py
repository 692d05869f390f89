"""The service's endpoint client on its own (a fake transport): the typed endpoint description, the
bounded latency record and the counted failures of its best-effort calls."""

from __future__ import annotations

import asyncio

import pytest
from unopush.core.workspace import Workspace
from unopush.errors import TransportError
from unopush.protocol import ComponentStatus, EeCommandReply, EndpointInfo, Keys, LeaseReply, WorkspaceRegion
from unopush.service import endpoint as ep
from unopush.transport.aio import Latest

PREFIX = "uno/t"
RECT = Workspace.rectangle((-0.22, 0.18), (-0.30, 0.30))


class FakeZenoh:
    """Answers a get on a key (relative to the prefix) from ``replies``: bytes, or an exception to raise."""

    def __init__(self) -> None:
        self.replies: dict[str, object] = {}

    def latest(self, key, decode):
        return Latest()

    def token(self, key) -> None:
        pass

    async def get(self, key, payload=None, timeout_s=2.0):
        reply = self.replies.get(key.removeprefix(PREFIX + "/"))
        if isinstance(reply, Exception):
            raise reply
        return [] if reply is None else [reply]

    def request(self, key, payload=None, timeout_s=2.0):
        """``AsyncZenoh.request``: the reply comes on the loop's next turn; an exception is raised at once,
        like the real one's."""
        reply = self.replies.get(key.removeprefix(PREFIX + "/"))
        if isinstance(reply, Exception):
            raise reply
        loop = asyncio.get_running_loop()
        fut = loop.create_future()
        loop.call_soon(fut.set_result, [] if reply is None else [reply])
        return fut


def status(ws: Workspace) -> ComponentStatus:
    info = EndpointInfo(kind="sim", mode="lockstep", workspace=WorkspaceRegion.from_workspace(ws), push_height_m=0.02,
                        pusher_radius_m=0.01, speed_limit_mps=0.1, max_path_length_m=20.0, retract_m=0.1,
                        command_timeout_s=0.5, tick_s=0.05)
    return ComponentStatus(component="endpoint", state="running", version="0", pid=1, uptime_s=0.0, endpoint=info)


@pytest.fixture
def fake():
    return FakeZenoh()


@pytest.fixture
def client(fake):
    return ep.EndpointClient(fake, Keys(PREFIX), "svc")


def test_workspace_comes_from_the_typed_endpoint_info(client):
    assert client.info is None and client.workspace is None
    client.status._set(status(RECT))
    assert client.info.kind == "sim" and client.workspace == RECT and client.workspace.is_rectangle
    assert client.workspace is client.workspace  # converted once per status
    tri = Workspace.polygon([(0.0, 0.0), (0.2, 0.0), (0.0, 0.2)])
    client.status._set(status(tri))
    assert client.workspace == tri


async def test_latencies_are_bounded_and_the_recent_ones_come_in_order(client, fake, monkeypatch):
    monkeypatch.setattr(ep, "LATENCY_WINDOW", 5)
    small = ep.EndpointClient(fake, Keys(PREFIX), "svc")
    fake.replies["ee/cmd"] = EeCommandReply(seq=0, accepted=True).to_bytes()
    for _ in range(8):
        await small.command("stop", speed_mps=0.0)
    assert len(small.recent_latencies(50)) == 5 and all(v >= 0 for v in small.recent_latencies(50))
    assert small.recent_latencies(3) == list(small._latencies_ms)[-3:]
    assert small.recent_latencies(50) == list(small._latencies_ms) and small.recent_latencies(0) == []


async def test_best_effort_failures_are_counted_not_raised(client, fake):
    fake.replies["lease/acquire"] = LeaseReply(granted=True, holder="service", lease="ab" * 16).to_bytes()
    await client.acquire()
    fake.replies["lease/release"] = TransportError("link down")
    await client.release()
    await client.stop()  # no reply: EndpointError inside, swallowed and counted
    fake.replies["ee/cmd"] = EeCommandReply(seq=0, accepted=False, reason="not the holder").to_bytes()
    assert await client.retract() is None
    fake.replies["status/endpoint"] = b"{not json"
    assert await client.refresh_status() is None
    assert dict(client.errors) == {"release": 1, "stop": 1, "retract": 1, "status": 1}


async def test_after_a_release_the_client_sends_no_stop(client, fake):
    fake.replies["lease/acquire"] = LeaseReply(granted=True, holder="service", lease="ab" * 16).to_bytes()
    await client.acquire()
    fake.replies["lease/release"] = LeaseReply(granted=False, reason="released").to_bytes()
    await client.release()
    fake.replies["ee/cmd"] = TransportError("must not be sent")
    await client.stop()  # nothing of the robot is this client's: no command, no failure
    assert dict(client.errors) == {}
