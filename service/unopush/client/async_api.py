"""The asyncio client of the UNO Push service: :class:`AsyncClient` (``unopush.AsyncClient``).

A thin layer over the synchronous :class:`~unopush.client.api.UnoPushClient`: every blocking Zenoh
call (open, queries, cancel) runs in a worker thread (``asyncio.to_thread``), and a goal's feedback,
result and the service's liveliness reach the event loop from Zenoh's threads through
``loop.call_soon_threadsafe``, so nothing blocks the loop::

    import asyncio
    import unopush

    async def main():
        async with unopush.AsyncClient("tcp/127.0.0.1:7447") as client:
            handle = await client.send_goal(unopush.Circle(0.15), model="cylinder-x")
            async for feedback in handle.feedback():
                print(feedback.state, feedback.error_mm)
            print(await handle.result())

    asyncio.run(main())

Errors are those of the synchronous client (``unopush.errors``).
"""

from __future__ import annotations

import asyncio
import collections
import logging
from collections.abc import AsyncIterator, Mapping, Sequence
from typing import Any

import zenoh

from unopush.client.api import CANCEL_AND_WAIT_S, QUERY_TIMEOUT_S, UnoPushClient, as_goal
from unopush.client.goal_handle import POLL_EVERY_S, SERVICE_GONE_GRACE_S, FeedbackCallback, undeclare_all
from unopush.client.goals import Reference, learning_goal, tracking_goal
from unopush.errors import GoalTimeout, ProtocolError, TransportError, UnoPushError
from unopush.protocol import (
    ComponentStatus,
    Goal,
    GoalFeedback,
    GoalResult,
    ModelRemoveReply,
    ModelReply,
    ModelSummary,
    decode,
)
from unopush.transport.session import ZenohConfig

log = logging.getLogger(__name__)
# feedback kept for a reader that lags behind (20 a second: 50 s of it); older messages are dropped
FEEDBACK_BACKLOG = 1000


class AsyncGoalHandle:
    """A goal sent by an :class:`AsyncClient`: ``async for fb in handle.feedback()``, ``await handle.result()``,
    ``await handle.cancel()``. Subscribed to the goal's feedback and result before the goal is sent.

    ``latest`` is the newest feedback; ``feedback()`` yields every message from the oldest kept on
    (at most :data:`FEEDBACK_BACKLOG`) until the goal ends."""

    def __init__(self, client: AsyncClient, goal: Goal, loop: asyncio.AbstractEventLoop):
        self.client = client
        self.goal = goal
        self.goal_id = goal.goal_id
        self.latest: GoalFeedback | None = None
        self._loop = loop
        self._backlog: collections.deque[GoalFeedback] = collections.deque(maxlen=FEEDBACK_BACKLOG)
        self._changed = asyncio.Event()
        self._result: asyncio.Future[GoalResult] = loop.create_future()
        self._subscribers: list[Any] = []
        self._gone_timer: asyncio.TimerHandle | None = None  # runs out SERVICE_GONE_GRACE_S after the token went

    # -- Zenoh side (worker thread / Zenoh threads) -------------------------------------------------
    def subscribe(self) -> None:
        """Declare the subscribers (blocking: call it in a worker thread)."""
        keys, session = self.client.sync.keys, self.client.sync.session
        post = self._loop.call_soon_threadsafe
        self._subscribers = [
            session.declare_subscriber(keys.goal_feedback(self.goal_id),
                                       lambda s: post(self._on_feedback, s.payload.to_bytes())),
            session.declare_subscriber(keys.goal_result(self.goal_id),
                                       lambda s: post(self._on_result, s.payload.to_bytes())),
            session.liveliness().declare_subscriber(keys.alive("service"), self._on_service_token, history=True),
        ]

    def _on_service_token(self, sample: zenoh.Sample) -> None:
        lost = sample.kind == zenoh.SampleKind.DELETE
        self._loop.call_soon_threadsafe(self._on_token_change, lost)

    def unsubscribe(self) -> None:
        undeclare_all(self._subscribers)
        self._subscribers = []

    # -- event loop side ---------------------------------------------------------------------------
    def _on_feedback(self, raw: bytes) -> None:
        try:
            self.latest = decode(GoalFeedback, raw)
        except ProtocolError as exc:
            log.debug("feedback of goal %s does not follow the contract: %s", self.goal_id, exc)
            return
        self._backlog.append(self.latest)
        self._changed.set()

    def _on_result(self, raw: bytes) -> None:
        try:
            self._settle(decode(GoalResult, raw))
        except ProtocolError as exc:
            self._fail(exc)

    def _on_token_change(self, lost: bool) -> None:
        """The token went (the goal is lost unless it is back within the grace) or came back."""
        if self._gone_timer is not None:
            self._gone_timer.cancel()
            self._gone_timer = None
        if lost and not self._result.done():
            self._gone_timer = self._loop.call_later(SERVICE_GONE_GRACE_S, self._on_service_gone)

    def _on_service_gone(self) -> None:
        self._fail(TransportError(f"the service went away while goal {self.goal_id} was running (its liveliness "
                                  f"token {self.client.sync.keys.alive('service')} is gone); the goal is lost"))

    def _settle(self, result: GoalResult) -> None:
        if not self._result.done():
            self._result.set_result(result)
        self._changed.set()

    def _fail(self, exc: BaseException) -> None:
        if not self._result.done():
            self._result.set_exception(exc)
        self._changed.set()

    @property
    def done(self) -> bool:
        return self._result.done()

    async def feedback(self) -> AsyncIterator[GoalFeedback]:
        """Every feedback message until the goal ends (then the iteration stops; ``result()`` has it).
        A goal lost with its service raises TransportError here too."""
        while True:
            while self._backlog:
                yield self._backlog.popleft()
            if self._result.done():
                self._result.result()  # raises if the goal was lost
                return
            self._changed.clear()
            try:
                await asyncio.wait_for(self._changed.wait(), POLL_EVERY_S)
            except TimeoutError:
                await self._poll()  # in case the result's sample was missed

    async def result(self, timeout_s: float | None = None) -> GoalResult:
        """The goal's result (GoalTimeout after ``timeout_s``, the goal left running; TransportError if
        the service went away)."""
        loop = asyncio.get_running_loop()
        deadline = None if timeout_s is None else loop.time() + timeout_s
        try:
            while not self._result.done():
                wait_s = POLL_EVERY_S if deadline is None else min(POLL_EVERY_S, deadline - loop.time())
                if wait_s <= 0:
                    raise GoalTimeout(self.goal_id, timeout_s or 0.0)
                try:
                    await asyncio.wait_for(asyncio.shield(self._result), wait_s)
                except TimeoutError:
                    await self._poll()
            return self._result.result()
        finally:
            if self._result.done():
                await self.close()

    async def wait(self, timeout_s: float | None = None, on_feedback: FeedbackCallback | None = None) -> GoalResult:
        """The result, calling ``on_feedback`` (on the event loop) with every feedback meanwhile; a
        cancelled task cancels the goal and waits for its end first, as Ctrl-C on ``unopush track``."""
        async def relay() -> None:
            async for fb in self.feedback():
                on_feedback(fb)

        relay_task = asyncio.create_task(relay()) if on_feedback is not None else None
        try:
            result = await self.result(timeout_s)
        except BaseException as exc:
            if relay_task is not None:
                relay_task.cancel()
            if isinstance(exc, asyncio.CancelledError):
                await asyncio.shield(self.cancel_and_wait())
            await asyncio.shield(self.close())
            raise
        if relay_task is not None:
            await relay_task  # it ends with the goal, after the last feedback kept
        return result

    async def cancel(self) -> list[str]:
        """Ask the service to cancel this goal (GoalNotActive if it already ended); ``result()`` follows."""
        return await self.client.cancel(self.goal_id)

    async def cancel_and_wait(self, timeout_s: float = CANCEL_AND_WAIT_S) -> GoalResult | None:
        """Cancel and wait up to ``timeout_s`` for the result (None if none came)."""
        result = await self.client.cancel_and_wait(self.goal_id, timeout_s)
        if result is not None:
            self._settle(result)
        await self.close()
        return result

    async def close(self) -> None:
        """Stop following the goal (it keeps running if it has not ended)."""
        if self._subscribers:
            await asyncio.to_thread(self.unsubscribe)

    async def _poll(self) -> None:
        try:
            polled = await self.client.result(self.goal_id)
        except UnoPushError as exc:
            log.debug("polling the result of %s: %s", self.goal_id, exc)
            return
        if polled is not None:
            self._settle(polled)


class AsyncClient:
    """One Zenoh session to one robot's service, for asyncio: ``async with AsyncClient(...) as client``.

    Arguments as :class:`~unopush.client.api.UnoPushClient`'s (``sync`` is that client, for anything
    not wrapped here)."""

    def __init__(self, connect: str | Sequence[str] | None = None, *, prefix: str | None = None,
                 zenoh_options: ZenohConfig | None = None, client_id: str = "python",
                 environ: Mapping[str, str] | None = None):
        self.sync = UnoPushClient(connect, prefix=prefix, zenoh_options=zenoh_options, client_id=client_id,
                                  environ=environ)

    @property
    def prefix(self) -> str:
        return self.sync.prefix

    async def open(self) -> AsyncClient:
        await asyncio.to_thread(self.sync.open)
        return self

    async def close(self) -> None:
        await asyncio.to_thread(self.sync.close)

    async def __aenter__(self) -> AsyncClient:
        return await self.open()

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    # -- status and models -------------------------------------------------------------------------
    async def status(self, timeout_s: float = 2.0) -> dict[str, ComponentStatus]:
        return await asyncio.to_thread(self.sync.status, timeout_s)

    async def models(self) -> list[ModelSummary]:
        return await asyncio.to_thread(self.sync.models)

    async def model(self, name: str) -> ModelReply:
        return await asyncio.to_thread(self.sync.model, name)

    async def remove_model(self, name: str) -> ModelRemoveReply:
        return await asyncio.to_thread(self.sync.remove_model, name)

    # -- goals -------------------------------------------------------------------------------------
    async def submit(self, goal: Goal | Mapping[str, Any]) -> AsyncGoalHandle:
        """Send a goal; the handle follows it. GoalRejected if the service refuses it."""
        handle = AsyncGoalHandle(self, as_goal(goal), asyncio.get_running_loop())
        await asyncio.to_thread(handle.subscribe)
        try:
            await asyncio.to_thread(self.sync.send, handle.goal)
        except BaseException:
            await asyncio.shield(handle.close())
            raise
        return handle

    async def send_goal(self, reference: Reference | Mapping[str, Any], *, model: str | None = None,
                        **options: Any) -> AsyncGoalHandle:
        """Send a tracking goal (options of :func:`unopush.client.goals.tracking_goal`); the handle follows it."""
        return await self.submit(tracking_goal(reference, model=model, client_id=self.sync.client_id, **options))

    async def track(self, reference: Reference | Mapping[str, Any], *, model: str | None = None,
                    on_feedback: FeedbackCallback | None = None, timeout_s: float = 900.0,
                    **options: Any) -> GoalResult:
        """Track ``reference`` and return the result; a cancelled task cancels the goal first."""
        handle = await self.send_goal(reference, model=model, **options)
        return await handle.wait(timeout_s, on_feedback)

    async def learn(self, save_as: str, *, pushes: int = 10, seed: int = 0,
                    on_feedback: FeedbackCallback | None = None, timeout_s: float = 600.0,
                    goal_id: str | None = None) -> GoalResult:
        """Learn models from ``pushes`` random pushes and store them as ``save_as``; the result."""
        goal = learning_goal(save_as, pushes=pushes, seed=seed, goal_id=goal_id, client_id=self.sync.client_id)
        return await (await self.submit(goal)).wait(timeout_s, on_feedback)

    async def cancel(self, goal_id: str | None = None) -> list[str]:
        """Cancel one goal (or every active goal); the ids cancelled. GoalNotActive if there was none."""
        return await asyncio.to_thread(self.sync.cancel, goal_id)

    async def cancel_and_wait(self, goal_id: str, timeout_s: float = CANCEL_AND_WAIT_S) -> GoalResult | None:
        return await asyncio.to_thread(self.sync.cancel_and_wait, goal_id, timeout_s)

    async def result(self, goal_id: str, *, wait: bool = False,
                     timeout_s: float = QUERY_TIMEOUT_S) -> GoalResult | None:
        return await asyncio.to_thread(lambda: self.sync.result(goal_id, wait=wait, timeout_s=timeout_s))
