"""`unopush sim reset|truth` without a simulator: a clear message and exit code 3, against a real router."""

import subprocess

import pytest
from unopush.transport.session import free_tcp_port

from tests.support.processes import BIN

pytestmark = pytest.mark.integration


@pytest.mark.parametrize("args", [["truth"], ["reset", "--object", "A"]])
def test_no_simulator_behind_the_router(router_endpoint, keys, args):
    out = subprocess.run([str(BIN / "unopush"), "sim", *args, "--connect", router_endpoint, "--prefix", keys.prefix],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 3, out
    assert "no simulator answered on " + keys.prefix in out.stdout


def test_no_router():
    out = subprocess.run([str(BIN / "unopush"), "sim", "truth", "--connect", f"tcp/127.0.0.1:{free_tcp_port()}"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 3, out
    assert out.stdout.startswith("no simulator: cannot open a Zenoh session"), out
