"""Bridge Zenoh's thread callbacks into one asyncio event loop.

Zenoh-python has no asyncio API: callbacks run on Zenoh's own threads. Everything here hands work to
the loop with ``call_soon_threadsafe`` / ``run_coroutine_threadsafe`` and never blocks a Zenoh
thread. Blocking calls (``session.get``) run in a worker thread.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import zenoh

from unopush.errors import ProtocolError, TransportError
from unopush.protocol import JSON_ENCODING, ErrorReply

log = logging.getLogger(__name__)
T = TypeVar("T")


@dataclass
class Stamped(Generic[T]):
    value: T
    received_monotonic_s: float

    @property
    def age_s(self) -> float:
        return time.monotonic() - self.received_monotonic_s


class Latest(Generic[T]):
    """The newest decoded value on a key (older values are dropped), plus an event per arrival."""

    def __init__(self) -> None:
        self.current: Stamped[T] | None = None
        self.count = 0
        self.rejected = 0
        self._waiters: list[tuple[Callable[[T], bool], asyncio.Future[T]]] = []

    def _set(self, value: T) -> None:
        self.current = Stamped(value, time.monotonic())
        self.count += 1
        still: list[tuple[Callable[[T], bool], asyncio.Future[T]]] = []
        for pred, fut in self._waiters:
            if fut.done():
                continue
            if pred(value):
                fut.set_result(value)
            else:
                still.append((pred, fut))
        self._waiters = still

    @property
    def value(self) -> T | None:
        return None if self.current is None else self.current.value

    async def wait_for(self, predicate: Callable[[T], bool], timeout_s: float) -> T | None:
        """The first value (current or future) satisfying ``predicate``, or None after the timeout."""
        if self.current is not None and predicate(self.current.value):
            return self.current.value
        fut: asyncio.Future[T] = asyncio.get_running_loop().create_future()
        self._waiters.append((predicate, fut))
        try:
            return await asyncio.wait_for(fut, timeout_s)
        except TimeoutError:
            return None


QueryHandler = Callable[[bytes | None], Awaitable[bytes]]


class AsyncZenoh:
    """One Zenoh session used from one asyncio loop."""

    def __init__(self, session: zenoh.Session, loop: asyncio.AbstractEventLoop):
        self.session = session
        self.loop = loop
        self._entities: list[Any] = []

    # -- subscriptions ----------------------------------------------------------------------
    def subscribe(self, key: str, on_sample: Callable[[zenoh.Sample], None]) -> None:
        """Call ``on_sample`` on the loop thread for every sample on ``key``."""

        def callback(sample: zenoh.Sample) -> None:
            try:
                self.loop.call_soon_threadsafe(on_sample, sample)
            except RuntimeError:  # loop closed during shutdown
                pass

        self._entities.append(self.session.declare_subscriber(key, callback))

    def latest(self, key: str, decode: Callable[[bytes], T]) -> Latest[T]:
        """Keep the newest value on ``key`` decoded by ``decode``; undecodable samples are counted."""
        slot: Latest[T] = Latest()

        def on_sample(sample: zenoh.Sample) -> None:
            try:
                slot._set(decode(sample.payload.to_bytes()))
            except ProtocolError as exc:
                slot.rejected += 1
                log.debug("dropped a bad sample on %s: %s", key, exc)

        self.subscribe(key, on_sample)
        return slot

    def watch_liveliness(self, key: str, on_change: Callable[[str, bool], None]) -> None:
        """``on_change(key, alive)`` on the loop thread for each token PUT/DELETE (with history)."""

        def callback(sample: zenoh.Sample) -> None:
            alive = sample.kind == zenoh.SampleKind.PUT
            try:
                self.loop.call_soon_threadsafe(on_change, str(sample.key_expr), alive)
            except RuntimeError:
                pass

        self._entities.append(self.session.liveliness().declare_subscriber(key, callback, history=True))

    def token(self, key: str) -> None:
        self._entities.append(self.session.liveliness().declare_token(key))

    # -- queryables ---------------------------------------------------------------------------
    def serve(self, key: str, handler: QueryHandler) -> None:
        """Answer queries on ``key`` with ``await handler(payload)``; a crash becomes an error reply."""

        # a wildcard query (status/*) must be answered on our own concrete key
        reply_key = None if "*" in key else key

        def callback(query: zenoh.Query) -> None:
            payload = None if query.payload is None else query.payload.to_bytes()
            try:
                asyncio.run_coroutine_threadsafe(self._answer(query, payload, handler, reply_key), self.loop)
            except RuntimeError:
                query.drop()

        self._entities.append(self.session.declare_queryable(key, callback))

    async def _answer(self, query: zenoh.Query, payload: bytes | None, handler: QueryHandler,
                      reply_key: str | None) -> None:
        try:
            reply = await handler(payload)
        except ProtocolError as exc:
            reply = ErrorReply(error=str(exc)[:1000], field=exc.field).to_bytes()
        except Exception as exc:  # no client message may crash the process
            log.exception("handler for %s failed", query.key_expr)
            reply = ErrorReply(error=f"internal error: {type(exc).__name__}: {exc}"[:1000]).to_bytes()
        try:
            query.reply(reply_key or query.key_expr, reply, encoding=JSON_ENCODING)
        finally:
            query.drop()

    # -- requests and puts --------------------------------------------------------------------
    async def get(self, key: str, payload: bytes | None = None, timeout_s: float = 2.0) -> list[bytes]:
        """All OK reply payloads of a get (in a worker thread: Zenoh's get blocks)."""

        def run() -> list[bytes]:
            out = []
            try:
                for reply in self.session.get(key, payload=payload, timeout=timeout_s):
                    if reply.ok is not None:
                        out.append(reply.ok.payload.to_bytes())
            except Exception as exc:
                raise TransportError(f"get {key} failed: {exc}") from exc
            return out

        return await asyncio.to_thread(run)

    def request(self, key: str, payload: bytes | None = None, timeout_s: float = 2.0) -> asyncio.Future[list[bytes]]:
        """Send a get now, from the calling (loop) thread, so requests leave in the order of the calls
        (``get``'s worker threads do not promise that); the future gets every OK reply payload when the
        query ends (all replies in, or the timeout)."""
        fut: asyncio.Future[list[bytes]] = self.loop.create_future()
        out: list[bytes] = []

        def on_reply(reply: zenoh.Reply) -> None:
            if reply.ok is not None:
                out.append(reply.ok.payload.to_bytes())

        def finish() -> None:
            if not fut.done():
                fut.set_result(out)

        def on_done() -> None:
            try:
                self.loop.call_soon_threadsafe(finish)
            except RuntimeError:  # the loop is closed: nobody waits any more
                pass

        try:
            self.session.get(key, zenoh.handlers.Callback(on_reply, on_done), payload=payload, timeout=timeout_s)
        except Exception as exc:
            raise TransportError(f"get {key} failed: {exc}") from exc
        return fut

    def put(self, key: str, payload: bytes) -> None:
        self.session.put(key, payload, encoding=JSON_ENCODING)

    def close(self) -> None:
        for entity in reversed(self._entities):
            try:
                entity.undeclare()
            except Exception:  # already gone with the session
                pass
        self._entities.clear()


def get_blocking(session: zenoh.Session, key: str, payload: bytes | None = None,
                 timeout_s: float = 2.0) -> list[bytes]:
    """Synchronous get for command-line clients: every OK reply payload."""
    try:
        return [r.ok.payload.to_bytes() for r in session.get(key, payload=payload, timeout=timeout_s)
                if r.ok is not None]
    except Exception as exc:
        raise TransportError(f"get {key} failed: {exc}") from exc
