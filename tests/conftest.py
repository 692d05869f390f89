"""Shared fixtures: a real Zenoh router (a Python session in router mode on a free loopback port,
multicast scouting off) and client sessions connected to it."""

from __future__ import annotations

import uuid

import pytest
from hypothesis import settings
from unopush.protocol import Keys
from unopush.transport.session import ZenohConfig, enable_zenoh_log, free_tcp_port, open_router, open_session

from tests.support.processes import ZENOH_LOG

enable_zenoh_log(ZENOH_LOG)

# property tests run without a per-example deadline (the machine is shared: a slow example is not a
# failure) and derandomised, so a CI run tests the same cases as the run before it
settings.register_profile("unopush", deadline=None, derandomize=True)
settings.load_profile("unopush")


def pytest_collection_modifyitems(config, items):
    """Leave the ``slow`` tests out unless the -m expression names them (``pytest -m slow``): an
    ``addopts = -m "not slow"`` would be replaced, not narrowed, by any other -m (``-m integration``)."""
    if "slow" in (config.option.markexpr or ""):
        return
    slow = [item for item in items if item.get_closest_marker("slow")]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [item for item in items if not item.get_closest_marker("slow")]


@pytest.fixture
def router_endpoint():
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    router = open_router(endpoint)
    yield endpoint
    router.close()


@pytest.fixture
def zenoh_config(router_endpoint) -> ZenohConfig:
    return ZenohConfig(connect=router_endpoint)


@pytest.fixture
def session(zenoh_config):
    s = open_session(zenoh_config)
    yield s
    s.close()


@pytest.fixture
def keys() -> Keys:
    # a fresh prefix per test keeps stray traffic of other tests out
    return Keys(f"uno/test{uuid.uuid4().hex[:8]}")


@pytest.fixture(scope="module")
def mod_router():
    """One router per test module, for modules that share an expensive process (sim, franky-sim)."""
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    router = open_router(endpoint)
    yield endpoint
    router.close()


@pytest.fixture(scope="module")
def mod_keys() -> Keys:
    return Keys(f"uno/mod{uuid.uuid4().hex[:8]}")
