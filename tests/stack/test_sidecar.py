"""Finding the perception sidecar: explicit path, PATH, a source checkout; on hardware a missing
sidecar stops `unopush up` with an error instead of running without poses."""

from __future__ import annotations

import os

import pytest
from unopush.errors import ConfigError, UnoPushError
from unopush.stack import sidecar
from unopush.stack.supervisor import Stack, StackConfig
from unopush.stack.up import main as up_main


def _executable(path):
    path.write_text("#!/bin/sh\nexit 0\n")
    path.chmod(0o755)
    return path


@pytest.fixture
def no_sidecar(tmp_path, monkeypatch):
    """No sidecar anywhere: an empty PATH, no variable, a source checkout without build/."""
    monkeypatch.setenv("PATH", str(tmp_path / "empty-bin"))
    monkeypatch.delenv(sidecar.ENV_BINARY, raising=False)
    monkeypatch.setattr(sidecar, "SOURCE_CHECKOUT", tmp_path / "checkout")
    (tmp_path / "checkout" / "perception_cpp").mkdir(parents=True)
    return tmp_path


def test_search_order_explicit_then_path_then_checkout(no_sidecar, monkeypatch):
    assert sidecar.find_perception_binary() is None
    built = no_sidecar / "checkout" / "build" / "perception_cpp" / sidecar.BINARY_NAME
    built.parent.mkdir(parents=True)
    _executable(built)
    assert sidecar.find_perception_binary() == built
    bin_dir = no_sidecar / "empty-bin"
    bin_dir.mkdir()
    on_path = _executable(bin_dir / sidecar.BINARY_NAME)
    assert sidecar.find_perception_binary() == on_path
    mine = _executable(no_sidecar / "mine")
    monkeypatch.chdir(no_sidecar)
    assert sidecar.find_perception_binary("mine") == mine  # relative to the working directory
    monkeypatch.setenv(sidecar.ENV_BINARY, str(mine))
    assert sidecar.find_perception_binary() == mine


def test_an_explicit_path_that_is_no_executable_is_an_error(no_sidecar):
    with pytest.raises(ConfigError, match="--perception-binary"):
        sidecar.find_perception_binary(no_sidecar / "missing")


def test_hardware_without_a_sidecar_is_an_error_not_a_run_without_poses(no_sidecar, capsys):
    stack = Stack(StackConfig(franka_host="192.0.2.1"), echo=False)
    assert stack.uses_perception
    with pytest.raises(UnoPushError, match="not found"):
        stack.start()
    assert not stack.children  # nothing was started
    assert up_main(["--franka", "192.0.2.1", "--listen", "tcp/127.0.0.1:1"]) == 1
    assert "uno-perception" in capsys.readouterr().out
    assert up_main(["--franka", "192.0.2.1", "--perception-binary", os.devnull]) == 1


def test_the_sim_runs_without_a_sidecar_when_none_is_found(no_sidecar):
    assert not Stack(StackConfig(), echo=False).uses_perception


def test_sim_only_pose_options_are_refused_on_hardware(capsys):
    with pytest.raises(SystemExit) as exc:
        up_main(["--franka", "192.0.2.1", "--truth-as-pose"])
    assert exc.value.code == 2 and "poses come from perception" in capsys.readouterr().err
