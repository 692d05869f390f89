"""How a process is seen on the network, the same for every endpoint (robot and camera): its
``status/<component>`` (published on a heartbeat and answered on query, on the component's own key:
the deploy ACL checks a reply against its key) and its ``alive/<component>`` liveliness token."""

from __future__ import annotations

from collections.abc import Callable

import zenoh

from unopush.protocol import Keys


class ComponentPresence:
    """``status``: the status bytes a query gets (a last heartbeat, or one built on the spot);
    ``encoding``: the Zenoh encoding of status messages (None: Zenoh's default)."""

    def __init__(self, keys: Keys, component: str, status: Callable[[], bytes], encoding: str | None = None):
        self.keys, self.component = keys, component
        self._status, self._encoding = status, encoding
        self._pub: zenoh.Publisher | None = None

    def declare(self, session: zenoh.Session) -> list:
        """The status publisher and queryable; the entities to keep (the publisher is held here)."""
        key = self.keys.status(self.component)
        opts = {} if self._encoding is None else {"encoding": self._encoding}
        self._pub = session.declare_publisher(key, **opts)
        return [session.declare_queryable(key, self._on_query)]

    def declare_alive(self, session: zenoh.Session) -> zenoh.LivelinessToken:
        """The liveliness token: declare it once the process really serves (its readiness)."""
        return session.liveliness().declare_token(self.keys.alive(self.component))

    def publish(self, payload: bytes) -> None:
        self._pub.put(payload)

    def _on_query(self, query: zenoh.Query) -> None:
        opts = {} if self._encoding is None else {"encoding": self._encoding}
        query.reply(self.keys.status(self.component), self._status(), **opts)
