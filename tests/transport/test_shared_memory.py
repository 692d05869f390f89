"""Zenoh's shared memory, measured in real processes: with it on (Zenoh's default), a session's first
message over 3 KB maps a 16 MiB pool into the sender; ``ZenohConfig(shared_memory=False)`` (the
service's default) sends it over the link and maps nothing. The service's goal-status list crosses
3 KB at about 50 kept goals, which stepped its memory mid-soak (docs/reliability.md, "Soak")."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from unopush.service.config import ServiceConfig
from unopush.transport.session import ZenohConfig

pytestmark = pytest.mark.integration

SENDER = r"""
import json, os, sys, time
from unopush.bench.rss import vm_rss_kb
from unopush.transport.session import ZenohConfig, open_session
cfg = ZenohConfig(connect=sys.argv[1], shared_memory=json.loads(sys.argv[2]))
s = open_session(cfg)
pub = s.declare_publisher(sys.argv[3])
time.sleep(0.5)
def shmem_kb():
    return vm_rss_kb(os.getpid(), "RssShmem")
before = shmem_kb()
for _ in range(5):
    pub.put(b"x" * 20000)  # a 20 KB status list, result or model
    time.sleep(0.1)
time.sleep(0.5)
print(json.dumps({"before_kb": before, "after_kb": shmem_kb()}), flush=True)
s.close()
"""


def _send(endpoint: str, session, key: str, shared_memory: bool | None) -> dict:
    """Run the sender in its own process; this process's session receives its five puts."""
    got: list[int] = []
    sub = session.declare_subscriber(key, lambda sample: got.append(len(sample.payload.to_bytes())))
    try:
        out = subprocess.run([sys.executable, "-c", SENDER, endpoint, json.dumps(shared_memory), key],
                             capture_output=True, text=True, timeout=60)
    finally:
        sub.undeclare()
    assert out.returncode == 0, out.stderr
    return {**json.loads(out.stdout.strip().splitlines()[-1]), "received": got}


def test_the_service_session_maps_no_pool_for_large_messages(router_endpoint, session, keys):
    assert ServiceConfig().zenoh.shared_memory is False
    off = _send(router_endpoint, session, f"{keys.prefix}/big-off", False)
    on = _send(router_endpoint, session, f"{keys.prefix}/big-on", None)
    assert off["received"] == [20000] * 5 and on["received"] == [20000] * 5, (off, on)
    assert off["after_kb"] - off["before_kb"] < 1024, off       # nothing mapped
    assert on["after_kb"] - on["before_kb"] >= 16 * 1024, on    # Zenoh's default: the 16 MiB pool


def test_the_option_reaches_the_zenoh_config():
    assert json.loads(ZenohConfig(shared_memory=False).to_zenoh().get_json("transport/shared_memory/enabled")) is False
    assert json.loads(ZenohConfig().to_zenoh().get_json("transport/shared_memory/enabled")) is True
