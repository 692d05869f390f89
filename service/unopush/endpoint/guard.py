"""The lease and command guard of the robot contract, shared by every endpoint (sim, Franka).

Pure logic, thread-safe, no Zenoh and no robot: Zenoh callbacks hand it raw payloads and liveliness
events; the endpoint's own thread asks it whether the lease was lost and what to report on
``ee/state``. The refusal strings are part of the contract (``docs/protocol.md``) and are verbatim.

Rules:

- ``acquire``: granted when the lease is free, with a new unguessable secret (``LeaseReply.lease``), or
  when the holder renews it with its current secret (the same secret again); else ``"held by <id>"``.
  A new holder starts a fresh ``seq`` history and has ``lease_token_grace_s`` to show its liveliness
  token ``lease/holder/<id>``; after that, a holder without a token loses the lease.
- ``release``: only the holder with its secret; frees the lease and reports a lease loss (the endpoint stops).
- token DELETE of the holder: frees the lease and reports a lease loss.
- ``check``: malformed → the decode error; not the holder (client id or secret wrong) → ``"not the
  holder"`` (the holder's ``seq`` history untouched); ``seq`` not
  increasing → ``"seq N not after M"``; a path needs ≥ 1 point, every point inside the workspace
  (:class:`unopush.core.workspace.Workspace`, boundary included: ``"outside workspace on x|y"``, or
  ``"outside workspace"`` within the bounds of a polygon), a positive speed not above the limit, a
  length under the limit.
"""

from __future__ import annotations

import hmac
import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from unopush.core.workspace import Workspace
from unopush.endpoint.motion import polyline_length
from unopush.errors import ProtocolError
from unopush.protocol import EeCommand, EeCommandReply, LeaseReply, LeaseRequest, decode, parse_json

# the default of both endpoints: the simulated Panda reaches all of it (``unopush bench reach``); a real
# cell measures its own (docs/franka.md)
DEFAULT_WORKSPACE = Workspace.rectangle((-0.22, 0.18), (-0.30, 0.30))


def outside_reason(workspace: Workspace, x: float, y: float) -> str | None:
    """None if (x, y) is inside the workspace (its boundary included), else the refusal reason: a
    point beyond the bounds is ``outside workspace on x|y`` (x checked first; for a rectangle that is
    every outside point), one within the bounds but outside a polygon ``outside workspace``."""
    (x0, x1), (y0, y1) = workspace.bounds
    if not x0 <= x <= x1:
        return "outside workspace on x"
    if not y0 <= y <= y1:
        return "outside workspace on y"
    if not workspace.is_rectangle and not workspace.contains(x, y):
        return "outside workspace"
    return None


@dataclass(frozen=True)
class GuardLimits:
    workspace: Workspace
    speed_limit_mps: float = 0.10      # m/s
    max_path_length_m: float = 20.0    # m
    lease_token_grace_s: float = 2.0   # s (monotonic) a new holder has to show its liveliness token


@dataclass(frozen=True)
class StateView:
    """A consistent snapshot of the guard for one ``ee/state`` message."""

    holder: str | None
    last_seq: int | None
    last_sent_wall_s: float | None
    refusals: int
    refusal_reason: str
    refused_since_accept: bool

    def overlay(self, status: str, reason: str) -> tuple[str, str]:
        """The status/reason to publish: a refusal since the last accepted command shows as
        ``refused`` when the arm is not moving, and as ``refused: <why>`` in the reason while it moves."""
        if not self.refused_since_accept:
            return status, reason
        if status == "moving":
            return status, f"refused: {self.refusal_reason}"
        return "refused", self.refusal_reason


def seq_of(raw: bytes) -> int:
    """The ``seq`` of a possibly malformed command, -1 if there is none (for the refusal reply); parsed
    within the same size and depth limits as every message."""
    try:
        obj = parse_json(raw)
    except ProtocolError:
        return -1
    seq = obj.get("seq", -1) if isinstance(obj, dict) else -1
    return seq if isinstance(seq, int) and not isinstance(seq, bool) else -1


class CommandGuard:
    def __init__(self, limits: GuardLimits, clock: Callable[[], float] = time.monotonic,
                 new_secret: Callable[[], str] = lambda: secrets.token_hex(16)):
        self.limits = limits
        self._clock = clock
        self._new_secret = new_secret  # a lease's secret: 128 random bits (tests pass a fixed one)
        self._lock = threading.Lock()
        self._holder: str | None = None
        self._secret = ""
        self._granted_at = 0.0
        self._tokens: set[str] = set()
        self._lost: set[str] = set()   # holders that lost the lease since the last take_lease_lost()
        self._last_seq: int | None = None
        self._last_sent_wall: float | None = None
        self._refusals = 0
        self._refusal_reason = ""
        self._refused_since_accept = False
        self._accepted = 0

    # -- read-only views --------------------------------------------------------------------------

    @property
    def holder(self) -> str | None:
        with self._lock:
            return self._holder

    @property
    def last_seq(self) -> int | None:
        with self._lock:
            return self._last_seq

    @property
    def refusals(self) -> int:
        with self._lock:
            return self._refusals

    def counters(self) -> dict[str, int]:
        with self._lock:
            return {"commands": self._accepted, "refusals": self._refusals}

    def view(self) -> StateView:
        with self._lock:
            return StateView(self._holder, self._last_seq, self._last_sent_wall, self._refusals,
                             self._refusal_reason, self._refused_since_accept)

    # -- lease ------------------------------------------------------------------------------------

    def acquire(self, raw: bytes) -> LeaseReply:
        try:
            req = decode(LeaseRequest, raw)
        except ProtocolError as exc:
            return LeaseReply(granted=False, reason=f"not valid: {exc}")
        with self._lock:
            if self._holder is None:
                self._last_seq, self._last_sent_wall = None, None
                self._holder, self._secret = req.client_id, self._new_secret()
                self._granted_at = self._clock()
                return LeaseReply(granted=True, holder=self._holder, lease=self._secret)
            if self._holds(req.client_id, req.lease):  # a renewal: same secret, same seq history
                self._granted_at = self._clock()
                return LeaseReply(granted=True, holder=self._holder, lease=self._secret)
            return LeaseReply(granted=False, holder=self._holder, reason=f"held by {self._holder}")

    def _holds(self, client_id: str, lease: str | None) -> bool:
        """``client_id`` with secret ``lease`` is the holder (constant-time secret comparison)."""
        return (self._holder is not None and client_id == self._holder and lease is not None
                and hmac.compare_digest(lease, self._secret))

    def release(self, raw: bytes) -> LeaseReply:
        try:
            req = decode(LeaseRequest, raw)
        except ProtocolError as exc:
            return LeaseReply(granted=False, reason=f"not valid: {exc}")
        with self._lock:
            if self._holds(req.client_id, req.lease):
                self._lost.add(self._holder)
                self._holder = None
                return LeaseReply(granted=False, holder=None, reason="released")
            return LeaseReply(granted=False, holder=self._holder, reason="not the holder")

    def token(self, client_id: str, alive: bool) -> None:
        """A liveliness PUT (alive) or DELETE on ``lease/holder/<client_id>``."""
        with self._lock:
            if alive:
                self._tokens.add(client_id)
                return
            self._tokens.discard(client_id)
            if client_id == self._holder:
                self._lost.add(client_id)
                self._holder = None

    def take_lease_lost(self) -> set[str]:
        """The clients that lost the lease since the last call (release, token DELETE, or no token
        after the grace period), each reported once; empty if none. The endpoint's own thread calls
        this every cycle, stops the robot when it is non-empty and drops the queued commands *of
        those clients only* (a new holder may already have queued its first command)."""
        with self._lock:
            if (self._holder is not None and self._holder not in self._tokens
                    and self._clock() - self._granted_at > self.limits.lease_token_grace_s):
                self._lost.add(self._holder)
                self._holder = None
            lost, self._lost = self._lost, set()
            return lost

    # -- commands ---------------------------------------------------------------------------------

    def check(self, raw: bytes, on_accept: Callable[[EeCommand], None] | None = None) -> EeCommandReply:
        """Validate one raw ``ee/cmd`` payload. ``on_accept`` runs under the guard's lock, so accepted
        commands reach the endpoint's queue in ``seq`` order."""
        with self._lock:
            try:
                cmd = decode(EeCommand, raw)
            except ProtocolError as exc:
                return self._refuse(seq_of(raw), str(exc))
            why = self._why_not(cmd)
            if why:
                return self._refuse(cmd.seq, why)
            self._last_seq, self._last_sent_wall = cmd.seq, cmd.sent_wall_s
            self._refused_since_accept = False
            self._accepted += 1
            if on_accept is not None:
                on_accept(cmd)
            return EeCommandReply(seq=cmd.seq, accepted=True)

    def _why_not(self, cmd: EeCommand) -> str | None:
        lim = self.limits
        if not self._holds(cmd.client_id, cmd.lease):
            return "not the holder"
        if self._last_seq is not None and cmd.seq <= self._last_seq:
            return f"seq {cmd.seq} not after {self._last_seq}"
        if cmd.kind != "path":
            return None
        if not cmd.points:
            return "path needs at least one point"
        for q in cmd.points:
            why = outside_reason(lim.workspace, q[0], q[1])
            if why:
                return why
        if cmd.speed_mps > lim.speed_limit_mps:
            return f"speed {cmd.speed_mps:g} above limit {lim.speed_limit_mps:g}"
        if cmd.speed_mps <= 0:
            return "speed must be positive"
        length = polyline_length(cmd.points)
        if length > lim.max_path_length_m:
            return f"path length {length:.3f} m above limit {lim.max_path_length_m:g}"
        return None

    def _refuse(self, seq: int, reason: str) -> EeCommandReply:
        self._refusals += 1
        self._refusal_reason = reason
        self._refused_since_accept = True
        return EeCommandReply(seq=seq, accepted=False, reason=reason)
