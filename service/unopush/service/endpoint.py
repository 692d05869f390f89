"""The service's side of the robot-endpoint contract: lease, end-effector commands, state.

The same client talks to the PyBullet sim and to a real-robot bridge: both serve the keys of
``unopush.protocol`` (``ee/cmd``, ``ee/state``, ``lease/*``).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence

from unopush.errors import EndpointError, ProtocolError
from unopush.protocol import (
    ComponentStatus,
    EeCommand,
    EeCommandReply,
    EeState,
    Keys,
    LeaseReply,
    LeaseRequest,
    decode,
)
from unopush.transport.aio import AsyncZenoh, Latest


class EndpointClient:
    def __init__(self, az: AsyncZenoh, keys: Keys, client_id: str, command_timeout_s: float = 1.0):
        self.az = az
        self.keys = keys
        self.client_id = client_id
        self.command_timeout_s = command_timeout_s
        self._seq = itertools.count(int(time.time() * 1000) % 1_000_000_000)
        self.state: Latest[EeState] = az.latest(keys.ee_state, lambda b: decode(EeState, b))
        self.status: Latest[ComponentStatus] = az.latest(keys.status("endpoint"),
                                                         lambda b: decode(ComponentStatus, b))
        self.latencies_ms: list[float] = []
        # the lease is tied to this token: if this process dies the endpoint stops the robot
        az.token(keys.lease_token(client_id))

    @property
    def workspace(self) -> tuple[tuple[float, float], tuple[float, float]] | None:
        status = self.status.value
        if status is None or "workspace" not in status.detail:
            return None
        ws = status.detail["workspace"]
        return (float(ws["x"][0]), float(ws["x"][1])), (float(ws["y"][0]), float(ws["y"][1]))

    async def refresh_status(self) -> ComponentStatus | None:
        for raw in await self.az.get(self.keys.status("endpoint"), timeout_s=1.0):
            try:
                status = decode(ComponentStatus, raw)
            except ProtocolError:
                continue
            self.status._set(status)
            return status
        return None

    async def acquire(self) -> None:
        req = LeaseRequest(client_id=self.client_id).to_bytes()
        replies = await self.az.get(self.keys.lease_acquire, req, timeout_s=2.0)
        if not replies:
            raise EndpointError("no robot endpoint answered the lease request")
        reply = decode(LeaseReply, replies[0])
        if not reply.granted:
            raise EndpointError(f"lease refused: {reply.reason or reply.holder}")

    async def release(self) -> None:
        try:
            await self.az.get(self.keys.lease_release, LeaseRequest(client_id=self.client_id).to_bytes(),
                              timeout_s=1.0)
        except Exception:
            pass

    async def command(self, kind: str, points: Sequence[Sequence[float]] = (), speed_mps: float = 0.05,
                      tick: int | None = None) -> EeCommandReply:
        cmd = EeCommand(seq=next(self._seq), client_id=self.client_id, kind=kind,
                        points=[[float(p[0]), float(p[1])] for p in points], speed_mps=speed_mps,
                        tick=tick, sent_wall_s=time.time())
        t0 = time.perf_counter()
        replies = await self.az.get(self.keys.ee_cmd, cmd.to_bytes(), timeout_s=self.command_timeout_s)
        self.latencies_ms.append((time.perf_counter() - t0) * 1e3)
        if not replies:
            raise EndpointError(f"the endpoint did not answer command {cmd.seq} ({kind})")
        try:
            reply = decode(EeCommandReply, replies[0])
        except ProtocolError as exc:
            raise EndpointError(f"bad reply to command {cmd.seq}: {exc}") from exc
        if not reply.accepted:
            raise EndpointError(f"command {cmd.seq} ({kind}) refused: {reply.reason}")
        return reply

    async def stop(self) -> None:
        """Best effort: a stop must never raise while the service is already handling a fault."""
        try:
            await self.command("stop", speed_mps=0.0)
        except Exception:
            pass

    async def retract(self) -> int | None:
        """Best effort: the seq of the accepted retract command, or None."""
        try:
            return (await self.command("safe", speed_mps=0.05)).seq
        except Exception:
            return None

    def finished(self, seq: int) -> bool:
        """Whether the endpoint reports command ``seq`` as no longer moving."""
        state = self.state.value
        return state is not None and state.command_seq == seq and state.status != "moving"
