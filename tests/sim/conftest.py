"""One router and one lockstep sim process per module (starting PyBullet and the Panda costs ~1 s)."""

from __future__ import annotations

import uuid

import pytest
from unopush.protocol import Keys
from unopush.transport.session import free_tcp_port, open_router

from tests.support.processes import unopush


@pytest.fixture(scope="module")
def mod_router():
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    router = open_router(endpoint)
    yield endpoint
    router.close()


@pytest.fixture(scope="module")
def mod_keys() -> Keys:
    return Keys(f"uno/simtest{uuid.uuid4().hex[:8]}")


@pytest.fixture(scope="module")
def sim_proc(mod_router, mod_keys):
    with unopush("sim", "--connect", mod_router, "--prefix", mod_keys.prefix, "--lockstep",
                 "--lockstep-timeout-s", "1.0", "--command-timeout-s", "30", name="sim") as proc:
        yield proc
