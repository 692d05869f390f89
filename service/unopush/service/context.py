"""What every goal shares with the service: the Zenoh session, keys, config, endpoint client,
the newest object pose, the model store, the peers' liveliness, the ticker factory and the
service's counters."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from unopush.protocol import Keys, ObjectPose
from unopush.service.config import ServiceConfig
from unopush.service.endpoint import EndpointClient
from unopush.service.model_store import ModelStore
from unopush.service.ticker import Ticker
from unopush.transport.aio import AsyncZenoh, Latest


@dataclass
class Peers:
    """Liveliness of the processes a goal depends on (updated from liveliness tokens)."""

    alive: dict[str, bool] = field(default_factory=dict)

    def lost(self, required: tuple[str, ...]) -> str | None:
        for name in required:
            if self.alive.get(name) is False:
                return f"{name} disappeared (liveliness token gone)"
        return None


@dataclass
class GoalContext:
    az: AsyncZenoh
    keys: Keys
    config: ServiceConfig
    endpoint: EndpointClient
    poses: Latest[ObjectPose]
    store: ModelStore
    peers: Peers
    make_ticker: Callable[[], Ticker]
    counters: dict[str, int] = field(default_factory=dict)  # the service status' counters
