"""The tick loop's path commands on the wall clock, sent without waiting for their replies.

The endpoint answers a command from the thread that runs its physics and camera, so a reply can take
about one render of the sim (46 ms of a 50 ms tick measured before this, docs/reliability.md "Soak"):
a loop that waits for it falls behind its 20 Hz. Commands leave in the order they are sent
(``AsyncZenoh.request``), so the endpoint's seq check still holds, and each reply is checked on a
later tick: a refusal or a missing reply ends the goal there, at most a tick or the command timeout
later. In lockstep the reply is awaited as before: the command must have reached the sim when the tick
is acknowledged, or runs would not repeat.
"""

from __future__ import annotations

from collections.abc import Sequence

from unopush.service.endpoint import EndpointClient, SentCommand


class CommandPipeline:
    def __init__(self, endpoint: EndpointClient):
        self.endpoint = endpoint
        self._in_flight: list[SentCommand] = []

    async def path(self, points: Sequence[Sequence[float]], speed_mps: float, tick: int, lockstep: bool) -> None:
        if lockstep:
            await self.endpoint.command("path", points, speed_mps, tick)
            return
        self.check()
        self._in_flight.append(self.endpoint.send("path", points, speed_mps, tick))

    def check(self) -> None:
        """Raise the EndpointError of the first answered command that was refused or not answered."""
        waiting = []
        for sent in self._in_flight:
            if sent.answered:
                sent.check()
            else:
                waiting.append(sent)
        self._in_flight = waiting

    @property
    def in_flight(self) -> int:
        return len(self._in_flight)

    def forget(self) -> None:
        """At the end of a phase: a command still on its way is superseded by the wind-down's stop."""
        self._in_flight = []
