"""A small test client of a robot endpoint (the sim or the Franka bridge: the same contract): lease with a
liveliness token, commands, an automatic ClockAck so a lockstep sim runs as fast as the machine allows,
and recorders of state / truth / frames."""

from __future__ import annotations

import threading
import time

import zenoh
from unopush.protocol import (
    Clock,
    ClockAck,
    EeCommand,
    EeCommandReply,
    EeState,
    ImageHeader,
    Keys,
    LeaseReply,
    LeaseRequest,
    SimReset,
    SimResetReply,
    TruthPose,
    decode,
)
from unopush.transport.session import ZenohConfig, open_session

REPLY_TIMEOUT_S = 10.0


class EndpointTestClient:
    def __init__(self, endpoint: str, keys: Keys, client_id: str = "tester", auto_ack: bool = True):
        self.keys = keys
        self.client_id = client_id
        self.s = open_session(ZenohConfig(connect=endpoint))
        self.lock = threading.Lock()
        self.states: list[EeState] = []
        self.truths: list[TruthPose] = []
        self.frames: list[tuple[ImageHeader, bytes]] = []
        self.clocks: list[Clock] = []
        self.seq = 0
        self.auto_ack = auto_ack
        self.token = None
        self.lease: str | None = None  # the secret of a granted lease
        self._subs = [
            self.s.declare_subscriber(keys.ee_state, self._on_state),
            self.s.declare_subscriber(keys.sim_truth, self._on_truth),
            self.s.declare_subscriber(keys.clock, self._on_clock),
        ]

    def _on_state(self, sample: zenoh.Sample) -> None:
        with self.lock:
            self.states.append(decode(EeState, sample.payload.to_bytes()))

    def _on_truth(self, sample: zenoh.Sample) -> None:
        with self.lock:
            self.truths.append(decode(TruthPose, sample.payload.to_bytes()))

    def _on_clock(self, sample: zenoh.Sample) -> None:
        c = decode(Clock, sample.payload.to_bytes())
        with self.lock:
            self.clocks.append(c)
        if self.auto_ack:
            self.s.put(self.keys.clock_ack, ClockAck(tick=c.tick, client_id=self.client_id).to_bytes())

    def ack(self, tick: int) -> None:
        self.s.put(self.keys.clock_ack, ClockAck(tick=tick, client_id=self.client_id).to_bytes())

    def last_tick(self) -> int:
        with self.lock:
            return self.clocks[-1].tick if self.clocks else -1

    def wait_clock(self, after_tick: int, timeout_s: float = 30.0) -> Clock:
        """The first clock message with a tick above ``after_tick``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                for c in self.clocks:
                    if c.tick > after_tick:
                        return c
            time.sleep(0.002)
        raise TimeoutError(f"no clock tick after {after_tick}")

    def record_frames(self, camera: str = "top") -> None:
        def cb(sample: zenoh.Sample) -> None:
            hdr = decode(ImageHeader, sample.attachment.to_bytes())
            with self.lock:
                self.frames.append((hdr, sample.payload.to_bytes()))
        self._subs.append(self.s.declare_subscriber(self.keys.camera_image(camera), cb))

    def query(self, key: str, payload: bytes | None = None) -> bytes:
        for reply in self.s.get(key, payload=payload, timeout=REPLY_TIMEOUT_S):
            if reply.ok is not None:
                return reply.ok.payload.to_bytes()
        raise TimeoutError(f"no reply on {key}")

    def acquire(self) -> LeaseReply:
        if self.token is None:
            self.token = self.s.liveliness().declare_token(self.keys.lease_token(self.client_id))
        reply = decode(LeaseReply, self.query(self.keys.lease_acquire,
                                              LeaseRequest(client_id=self.client_id, lease=self.lease).to_bytes()))
        if reply.granted:
            self.lease = reply.lease
        return reply

    def release(self) -> LeaseReply:
        return decode(LeaseReply, self.query(self.keys.lease_release,
                                             LeaseRequest(client_id=self.client_id, lease=self.lease).to_bytes()))

    def command(self, kind: str, points=(), speed: float = 0.05, seq: int | None = None,
                client_id: str | None = None, tick: int | None = None) -> EeCommandReply:
        if seq is None:
            self.seq += 1
            seq = self.seq
        cmd = EeCommand(seq=seq, client_id=client_id or self.client_id, lease=self.lease or "", kind=kind,
                        points=[list(p) for p in points],
                        speed_mps=speed, sent_wall_s=time.time(), tick=tick)
        return self.raw_command(cmd.to_bytes())

    def raw_command(self, payload: bytes) -> EeCommandReply:
        return decode(EeCommandReply, self.query(self.keys.ee_cmd, payload))

    def reset(self, **kw) -> SimResetReply:
        return decode(SimResetReply, self.query(self.keys.sim_reset, SimReset(**kw).to_bytes()))

    def truth(self) -> TruthPose:
        return decode(TruthPose, self.query(self.keys.sim_truth))

    def clear(self) -> None:
        with self.lock:
            self.states.clear()
            self.truths.clear()
            self.frames.clear()

    def wait_state(self, pred, timeout_s: float = 30.0) -> EeState:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                for st in reversed(self.states):
                    if pred(st):
                        return st
            time.sleep(0.01)
        with self.lock:
            last = self.states[-1] if self.states else None
        raise TimeoutError(f"state condition not met; last state {last}")

    def latest_state(self) -> EeState:
        return self.wait_state(lambda st: True, 10.0)

    def close(self) -> None:
        if getattr(self, "_closed", False):
            return
        self._closed = True
        for sub in self._subs:
            sub.undeclare()
        if self.token is not None:
            self.token.undeclare()
        self.s.close()
