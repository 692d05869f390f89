"""The service's side of the robot-endpoint contract: lease, end-effector commands, state.

The same client talks to the PyBullet sim and to a real-robot bridge: both serve the keys of
``unopush.protocol`` (``ee/cmd``, ``ee/state``, ``lease/*``) and describe themselves in the typed
``EndpointInfo`` of their ``status/endpoint``.
"""

from __future__ import annotations

import asyncio
import itertools
import logging
import time
from collections import Counter
from collections.abc import Sequence

from unopush.core.workspace import Workspace
from unopush.errors import EndpointError, EndpointUnanswered, ProtocolError
from unopush.protocol import (
    ComponentStatus,
    EeCommand,
    EeCommandReply,
    EeState,
    EndpointInfo,
    Keys,
    LeaseReply,
    LeaseRequest,
    decode,
)
from unopush.service.timing import FloatRing
from unopush.transport.aio import AsyncZenoh, Latest

log = logging.getLogger("unopush.service.endpoint")
# command round trips kept for the timing statistics: a 600 s goal at 20 Hz (the default longest goal)
LATENCY_WINDOW = 12_000


class SentCommand:
    """A command on its way: its reply is checked when :meth:`reply` is awaited, or (:meth:`check`)
    once it has come."""

    def __init__(self, seq: int, kind: str, replies: asyncio.Future[list[bytes]]):
        self.seq = seq
        self.kind = kind
        self._replies = replies

    @property
    def answered(self) -> bool:
        return self._replies.done()

    async def reply(self) -> EeCommandReply:
        return self._checked(await self._replies)

    def check(self) -> EeCommandReply:
        """The reply of an answered command (``answered``), checked like :meth:`reply`."""
        return self._checked(self._replies.result())

    def _checked(self, replies: list[bytes]) -> EeCommandReply:
        if not replies:
            raise EndpointUnanswered(f"the endpoint did not answer command {self.seq} ({self.kind})")
        try:
            reply = decode(EeCommandReply, replies[0])
        except ProtocolError as exc:
            raise EndpointError(f"bad reply to command {self.seq}: {exc}") from exc
        if not reply.accepted:
            raise EndpointError(f"command {self.seq} ({self.kind}) refused: {reply.reason}")
        return reply


class EndpointClient:
    def __init__(self, az: AsyncZenoh, keys: Keys, client_id: str, command_timeout_s: float = 1.0):
        self.az = az
        self.keys = keys
        self.client_id = client_id
        self.command_timeout_s = command_timeout_s
        self._seq = itertools.count(int(time.time() * 1000) % 1_000_000_000)
        self._lease = ""  # the secret of the lease this client holds (LeaseReply.lease)
        self.state: Latest[EeState] = az.latest(keys.ee_state, lambda b: decode(EeState, b))
        self.status: Latest[ComponentStatus] = az.latest(keys.status("endpoint"),
                                                         lambda b: decode(ComponentStatus, b))
        self._latencies_ms = FloatRing(LATENCY_WINDOW)
        # failures of the best-effort calls (release, stop, retract) and of status replies, by call
        self.errors: Counter[str] = Counter()
        self._workspace_of: tuple[EndpointInfo | None, Workspace | None] = (None, None)
        # the lease is tied to this token: if this process dies the endpoint stops the robot
        az.token(keys.lease_token(client_id))

    # -- what the endpoint published --------------------------------------------------------------

    @property
    def info(self) -> EndpointInfo | None:
        """The endpoint's typed description from its latest status, None before one arrived."""
        status = self.status.value
        return None if status is None else status.endpoint

    @property
    def workspace(self) -> Workspace | None:
        """The endpoint's workspace, None while unknown (converted once per published status)."""
        info = self.info
        seen, ws = self._workspace_of
        if info is not seen:
            ws = None if info is None else info.workspace.to_workspace()
            self._workspace_of = (info, ws)
        return ws

    def recent_latencies(self, n: int) -> list[float]:
        """The last ``n`` command round trips (ms), oldest first (fewer if fewer were measured)."""
        return self._latencies_ms.newest(n)

    async def refresh_status(self) -> ComponentStatus | None:
        for raw in await self.az.get(self.keys.status("endpoint"), timeout_s=1.0):
            try:
                status = decode(ComponentStatus, raw)
            except ProtocolError as exc:
                self._failed("status", exc)
                continue
            self.status._set(status)
            return status
        return None

    # -- lease and commands -----------------------------------------------------------------------

    async def acquire(self) -> None:
        # the secret of a lease still held (a release that failed) renews it
        req = LeaseRequest(client_id=self.client_id, lease=self._lease or None).to_bytes()
        replies = await self.az.get(self.keys.lease_acquire, req, timeout_s=2.0)
        if not replies:
            raise EndpointError("no robot endpoint answered the lease request")
        reply = decode(LeaseReply, replies[0])
        if not reply.granted:
            raise EndpointError(f"lease refused: {reply.reason or reply.holder}")
        self._lease = reply.lease or ""

    async def release(self, timeout_s: float = 1.0) -> None:
        """Best effort: a failure is logged and counted (the endpoint frees the lease when the token goes;
        a lease this client still holds is renewed by its next acquire)."""
        try:
            req = LeaseRequest(client_id=self.client_id, lease=self._lease or None).to_bytes()
            replies = await self.az.get(self.keys.lease_release, req, timeout_s=timeout_s)
        except Exception as exc:  # noqa: BLE001 - best effort, counted
            self._failed("release", exc)
            return
        if replies and decode(LeaseReply, replies[0]).reason == "released":
            self._lease = ""  # nothing of the robot is this client's any more

    async def command(self, kind: str, points: Sequence[Sequence[float]] = (), speed_mps: float = 0.05,
                      tick: int | None = None) -> EeCommandReply:
        """Send a command and wait for the endpoint's reply; a refusal or no reply raises EndpointError."""
        return await self.send(kind, points, speed_mps, tick).reply()

    def send(self, kind: str, points: Sequence[Sequence[float]] = (), speed_mps: float = 0.05,
             tick: int | None = None) -> SentCommand:
        """Send a command now (commands reach the endpoint in the order they are sent) without waiting."""
        cmd = EeCommand(seq=next(self._seq), client_id=self.client_id, lease=self._lease, kind=kind,
                        points=[[float(p[0]), float(p[1])] for p in points], speed_mps=speed_mps,
                        tick=tick, sent_wall_s=time.time())
        t0 = time.perf_counter()
        replies = self.az.request(self.keys.ee_cmd, cmd.to_bytes(), timeout_s=self.command_timeout_s)
        replies.add_done_callback(lambda _: self._latencies_ms.append((time.perf_counter() - t0) * 1e3))
        return SentCommand(cmd.seq, kind, replies)

    async def stop(self) -> bool:
        """Best effort: a stop must never raise while the service is already handling a fault; a
        failure is logged and counted. Without a lease there is nothing to stop: the endpoint stopped
        the arm when the lease ended, and its guard would refuse the command anyway. False when the
        endpoint did not answer (it will not answer what follows either)."""
        if not self._lease:
            return True
        try:
            await self.command("stop", speed_mps=0.0)
        except EndpointUnanswered as exc:
            self._failed("stop", exc)
            return False
        except Exception as exc:  # noqa: BLE001 - best effort, counted
            self._failed("stop", exc)
        return True

    async def retract(self) -> int | None:
        """Best effort: the seq of the accepted retract command, or None (logged and counted)."""
        try:
            return (await self.command("safe", speed_mps=0.05)).seq
        except Exception as exc:  # noqa: BLE001 - best effort, counted
            self._failed("retract", exc)
            return None

    def finished(self, seq: int) -> bool:
        """Whether the endpoint reports command ``seq`` as no longer moving."""
        state = self.state.value
        return state is not None and state.command_seq == seq and state.status != "moving"

    def _failed(self, call: str, exc: BaseException) -> None:
        self.errors[call] += 1
        log.warning("endpoint %s failed (%d so far): %s", call, self.errors[call], exc)
