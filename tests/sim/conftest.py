"""One router and one lockstep sim process per module (starting PyBullet and the Panda costs ~1 s)."""

from __future__ import annotations

import pytest

from tests.support.processes import unopush


@pytest.fixture(scope="module")
def sim_proc(mod_router, mod_keys):
    with unopush("sim", "--connect", mod_router, "--prefix", mod_keys.prefix, "--lockstep",
                 "--lockstep-timeout-s", "1.0", "--command-timeout-s", "30", name="sim") as proc:
        yield proc
