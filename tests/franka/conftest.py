"""The Franka bridge against the real libfranka protocol: a franky-sim (MuJoCo) server on a loopback
address, a real Zenoh router and the `unopush franka` process, one set per module.

If franky-sim cannot start (not installed, no EGL for MuJoCo), the tests are skipped with the
simulator's own message as the reason; they never pass silently."""

from __future__ import annotations

import json
import os
import random
import sys

import pytest

from tests.support.endpoint_client import EndpointTestClient
from tests.support.processes import ManagedProcess, unopush

# the table frame sits 0.40 m above the robot base, 0.50 m in front of it: push height 0.42 m in
# the base frame, a little below franky-sim's start pose (0.554, 0, 0.521)
TABLE_POSE = ("0.5", "0.0", "0.40", "0.0")
PUSH_HEIGHT_M = 0.02
SIM_READY_TIMEOUT_S = 90.0


@pytest.fixture(scope="module")
def robot_host() -> str:
    # libfranka's ports are fixed (1337/1338): a random loopback address keeps parallel runs apart
    return f"127.0.{random.randint(1, 254)}.{random.randint(1, 254)}"


@pytest.fixture(scope="module")
def franky_sim(robot_host):
    proc = ManagedProcess([sys.executable, "-m", "unopush.franka.simserver", "--host", robot_host],
                          name="franky-sim", ready_timeout_s=SIM_READY_TIMEOUT_S,
                          env={"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")})
    try:
        proc.start()
    except (RuntimeError, TimeoutError) as exc:
        pytest.skip(f"franky-sim could not start: {exc}")
    yield proc
    proc.stop()


# franky-sim runs slower than real time, much slower when the shared machine is loaded: a wider
# tracking-error fault threshold than the real-robot default (0.03 m) keeps a starved simulator from
# tripping it; everything else is the default configuration
TEST_CONFIG = {"max_tracking_error_m": 0.08}


@pytest.fixture(scope="module")
def bridge(franky_sim, robot_host, mod_router, mod_keys, tmp_path_factory):
    cfg = tmp_path_factory.mktemp("franka") / "franka.json"
    cfg.write_text(json.dumps(TEST_CONFIG))
    with unopush("franka", "--host", robot_host, "--config", str(cfg), "--connect", mod_router,
                 "--prefix", mod_keys.prefix,
                 "--table-pose", *TABLE_POSE, "--push-height-m", str(PUSH_HEIGHT_M), "--command-timeout-s", "30",
                 name="franka", ready_timeout_s=60) as proc:
        yield proc


@pytest.fixture(scope="module")
def client(bridge, mod_router, mod_keys):
    c = EndpointTestClient(mod_router, mod_keys, client_id="tester", auto_ack=False)
    assert c.acquire().granted
    yield c
    c.close()
