"""The Zenoh side of the robot contract, the same for every robot endpoint (PyBullet sim, Franka bridge).

``RobotContractServer`` serves ``lease/acquire`` and ``lease/release``, checks every ``ee/cmd`` with the
shared ``CommandGuard`` into a command queue, follows the holders' liveliness tokens
(``lease/holder/*``), answers the ``status/endpoint`` queryable, publishes ``ee/state`` and
``status/endpoint`` and holds the ``alive/endpoint`` token. A backend only moves its robot: on its own
thread it takes the queued commands (``take_commands``), asks the guard for lease losses
(``drop_commands_of`` the clients that lost it) and hands its state and status to ``publish_state`` and
``publish_status``. The Zenoh callbacks never touch the robot. Status and liveliness go through
``ComponentPresence``, as the camera endpoint's do.
"""

from __future__ import annotations

import queue
from collections.abc import Callable

import zenoh

from unopush.endpoint.guard import CommandGuard, GuardLimits
from unopush.endpoint.presence import ComponentPresence
from unopush.protocol import EeCommand, Keys


def query_payload(query: zenoh.Query) -> bytes:
    return query.payload.to_bytes() if query.payload is not None else b""


class RobotContractServer:
    """See the module docstring. ``status``: the status bytes to answer a query with (the backend's
    last heartbeat, or one built on the spot)."""

    def __init__(self, keys: Keys, limits: GuardLimits, status: Callable[[], bytes]):
        self.keys = keys
        self.guard = CommandGuard(limits)
        self.commands: queue.SimpleQueue[EeCommand] = queue.SimpleQueue()
        self.presence = ComponentPresence(keys, "endpoint", status)
        self._pub_state: zenoh.Publisher | None = None

    def declare(self, session: zenoh.Session) -> list:
        """Declare the contract's publishers, queryables and token subscriber on ``session``; the
        entities to keep alive (the publishers are held here)."""
        k = self.keys
        self._pub_state = session.declare_publisher(k.ee_state, congestion_control=zenoh.CongestionControl.DROP)
        return [
            *self.presence.declare(session),
            session.declare_queryable(k.lease_acquire, self._on_acquire),
            session.declare_queryable(k.lease_release, self._on_release),
            session.declare_queryable(k.ee_cmd, self._on_cmd),
            session.liveliness().declare_subscriber(k.lease_tokens, self._on_token, history=True),
        ]

    def declare_alive(self, session: zenoh.Session) -> zenoh.LivelinessToken:
        return self.presence.declare_alive(session)

    # -- the backend's side (its own thread) ------------------------------------------------------

    def publish_state(self, payload: bytes) -> None:
        self._pub_state.put(payload)

    def publish_status(self, payload: bytes) -> None:
        self.presence.publish(payload)

    def take_commands(self) -> list[EeCommand]:
        """The accepted commands queued since the last call, in ``seq`` order."""
        out = []
        while True:
            try:
                out.append(self.commands.get_nowait())
            except queue.Empty:
                return out

    def drop_commands_of(self, clients: set[str] | None = None) -> None:
        """Drop the queued commands of ``clients`` (all if None): a new holder's stay queued."""
        for cmd in self.take_commands():
            if clients is not None and cmd.client_id not in clients:
                self.commands.put(cmd)

    # -- Zenoh callbacks ----------------------------------------------------------------------------

    def _on_acquire(self, query: zenoh.Query) -> None:
        query.reply(query.key_expr, self.guard.acquire(query_payload(query)).to_bytes())

    def _on_release(self, query: zenoh.Query) -> None:
        query.reply(query.key_expr, self.guard.release(query_payload(query)).to_bytes())

    def _on_token(self, sample: zenoh.Sample) -> None:
        client = str(sample.key_expr).rsplit("/", 1)[-1]
        self.guard.token(client, alive=sample.kind != zenoh.SampleKind.DELETE)

    def _on_cmd(self, query: zenoh.Query) -> None:
        query.reply(query.key_expr, self.guard.check(query_payload(query), on_accept=self.commands.put).to_bytes())
