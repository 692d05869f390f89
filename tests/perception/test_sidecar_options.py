"""uno-perception's Zenoh options, read as the unopush commands read theirs: -e/--connect,
-c/--zenoh-config (ZENOH_CONFIG), UNOPUSH_PREFIX and the router credentials from the environment.
``--check-config`` builds the Zenoh config without opening a session."""

from __future__ import annotations

import os
import subprocess

import pytest
from unopush.bench.perception import BINARY as PERCEPTION_BINARY
from unopush.tagmap import shipped_tag_map_path

from tests.support.deploy import DEPLOY

TAGS_FILE = shipped_tag_map_path()
pytestmark = pytest.mark.skipif(not PERCEPTION_BINARY.exists(), reason="uno-perception not built (make cpp)")
CLIENT_FILE = str(DEPLOY / "zenoh-client.json5")


def check(*args: str, **env: str) -> subprocess.CompletedProcess[str]:
    clean = {k: v for k, v in os.environ.items() if not k.startswith(("UNOPUSH_", "ZENOH_"))}
    return subprocess.run([str(PERCEPTION_BINARY), "--tags", str(TAGS_FILE), *args, "--check-config"],
                          env={**clean, **env}, capture_output=True, text=True, timeout=60)


def test_without_options_it_is_a_client_of_the_default_router_without_credentials():
    run = check()
    assert run.returncode == 0, run.stderr
    assert "prefix uno/panda, camera top, connect tcp/127.0.0.1:7447, no credentials of its own" in run.stdout


def test_the_prefix_comes_from_the_environment_unless_given():
    assert "prefix uno/env," in check(UNOPUSH_PREFIX="uno/env").stdout
    assert "prefix uno/cli," in check("--prefix", "uno/cli", UNOPUSH_PREFIX="uno/env").stdout


def test_the_config_file_and_the_credentials_come_from_the_environment_and_connect_goes_on_top():
    run = check(ZENOH_CONFIG=CLIENT_FILE, UNOPUSH_ZENOH_USER="perception", UNOPUSH_ZENOH_PASSWORD="pw")
    assert run.returncode == 0, run.stderr
    assert f"the endpoints of {CLIENT_FILE}, user perception, Zenoh config {CLIENT_FILE}" in run.stdout
    for flag in ("-c", "--zenoh-config", "--config"):
        run = check(flag, CLIENT_FILE, "-e", "tcp/10.0.0.1:7447", UNOPUSH_CONNECT="tcp/10.0.0.2:7447")
        assert run.returncode == 0 and f"connect tcp/10.0.0.1:7447, no credentials of its own, Zenoh config " \
            f"{CLIENT_FILE}" in run.stdout, run.stdout + run.stderr


def test_a_config_file_zenoh_refuses_is_a_usage_error(tmp_path):
    bad = tmp_path / "bad.json5"
    bad.write_text('{ mode: "client", scouting: 3 }')
    run = check("--zenoh-config", str(bad))
    assert run.returncode == 2 and f"Zenoh config file {bad}" in run.stderr, run.stderr
    run = check("--zenoh-config", str(tmp_path / "missing.json5"))
    assert run.returncode == 2 and "missing.json5" in run.stderr, run.stderr


def test_zenoh_tool_options_connect_repeated_listen_mode_and_cfg():
    run = check("-e", "tcp/127.0.0.1:7001", "--connect", "tcp/127.0.0.1:7002", "-l", "tcp/127.0.0.1:7003",
                "-m", "peer", "--cfg", "scouting/multicast/enabled:false", UNOPUSH_CONNECT="tcp/10.0.0.2:7447")
    assert run.returncode == 0, run.stderr
    assert ("connect tcp/127.0.0.1:7001,tcp/127.0.0.1:7002, listen tcp/127.0.0.1:7003, mode peer, "
            "no credentials of its own, 1 --cfg") in run.stdout, run.stdout


@pytest.mark.parametrize("args, needle", [(("--cfg", "no-colon"), "expected KEY:VALUE"),
                                          (("--cfg", "mode:\"bogus\""), "Zenoh setting mode"),
                                          (("-m", "server"), "--mode: one of peer, client, router")])
def test_bad_zenoh_options_are_usage_errors(args, needle):
    run = check(*args)
    assert run.returncode == 2 and needle in run.stderr, run.stderr
