"""`unopush view` against the real stack (router, lockstep sim, service): a Foxglove WebSocket client
gets the channel advertisement, then the object poses and the feedback of a running goal; the goal's
own run record is complete, with the same channels."""

from __future__ import annotations

import asyncio
import json
import struct
import time
from pathlib import Path

import pytest
from unopush.service.record_channels import topics
from unopush.service.record_reader import read_record
from unopush.transport.session import free_tcp_port

from tests.service.stack import ServiceStack, goal
from tests.support.processes import unopush

websockets = pytest.importorskip("websockets")

pytestmark = pytest.mark.integration

SUBPROTOCOL = "foxglove.sdk.v1"  # the Foxglove WebSocket protocol as foxglove-sdk 0.30 names it
GOAL_TIMEOUT_S = 120.0
LIVE = ("/object/pose", "/pusher/pose", "/tf", "/ee/state", "/feedback", "/result", "/object/path", "/workspace")


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    s = ServiceStack(tmp_path_factory.mktemp("view")).start()
    yield s
    s.stop()


async def advertised(ws, timeout_s: float = 20.0) -> dict[str, dict]:
    """topic -> channel of the server's advertisements, once every live channel is in."""
    channels: dict[str, dict] = {}
    deadline = time.monotonic() + timeout_s
    while not set(LIVE) <= set(channels):
        msg = await asyncio.wait_for(ws.recv(), max(0.1, deadline - time.monotonic()))
        if isinstance(msg, str):
            data = json.loads(msg)
            if data.get("op") == "advertise":
                channels.update({c["topic"]: c for c in data["channels"]})
    return channels


async def test_the_live_view_streams_a_running_goal(stack):
    port = free_tcp_port()
    view = unopush("view", *stack.common, "--port", str(port), name="view").start()
    try:
        async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL],
                                      max_size=None) as ws:
            channels = await advertised(ws)
            assert {t: channels[t]["schemaName"] for t in LIVE} == {t: topics()[t] for t in LIVE}
            assert channels["/object/pose"]["encoding"] == "protobuf" and channels["/feedback"]["encoding"] == "json"
            by_id = {i: channels[t]["id"] for i, t in enumerate(LIVE, start=1)}
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": i, "channelId": cid} for i, cid in by_id.items()]}))
            g = goal(reference=None, models={"source": "learn", "pushes": 2, "save_as": "view-test"})
            reply = stack.send(g)
            assert reply["accepted"], reply
            received = await receive_until_result(ws, g["goal_id"])
            assert received["/object/pose"] > 0 and received["/tf"] > 0 and received["/ee/state"] > 0
            assert received["/feedback"] > 0 and received["/result"] == 1
            assert received["/workspace"] > 0 and received["/object/path"] > 0  # 1 Hz: the status, the path
    finally:
        view.stop()
    result = stack.wait_result(g["goal_id"], 10.0)
    record = read_record(Path(result.record) / "run.mcap")
    assert record.complete and 0 < record.counts["/feedback"] == record.counts["/object/pose"] <= result.steps
    assert {t: c[0] for t, c in record.channels.items()} == {t: s for t, s in topics().items() if t != "/reference"}
    assert record.json_messages["/result"][0]["goal_id"] == g["goal_id"]


async def receive_until_result(ws, goal_id: str) -> dict[str, int]:
    """Messages per topic (subscription ids are 1.. in LIVE's order) until the goal's result arrives."""
    counts = dict.fromkeys(LIVE, 0)
    deadline = time.monotonic() + GOAL_TIMEOUT_S
    while True:
        msg = await asyncio.wait_for(ws.recv(), max(0.1, deadline - time.monotonic()))
        if isinstance(msg, str) or msg[0] != 0x01:  # 0x01: a message data frame
            continue
        sub_id, _log_time = struct.unpack_from("<IQ", msg, 1)
        topic = LIVE[sub_id - 1]
        counts[topic] += 1
        if topic == "/feedback":
            assert json.loads(msg[13:])["goal_id"] == goal_id
        if topic == "/result" and json.loads(msg[13:])["goal_id"] == goal_id:
            return counts
