"""The wheel as a new user gets it: built from the sources alone, installed into a fresh venv with only
the `[sim]` extra (no dev tools, no source tree on the path), used from a folder outside the checkout:
`unopush --help`, `unopush up --truth-as-pose --no-camera`, a 3-push `learn` whose model lands in the
user data folder, a clean Ctrl-C; then without PyBullet the robot-side commands still start and
`unopush sim` says which extra to install."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
import zipfile
from pathlib import Path

import pytest
from unopush.transport.session import free_tcp_port

from tests.support.processes import REPO, ManagedProcess

# wheel build ~15 s, the install of the runtime dependencies from the warm pip cache ~60-90 s, the stack
# and 3 lockstep pushes ~30 s on a loaded 2-core machine
pytestmark = [pytest.mark.integration, pytest.mark.timeout(600)]

SOURCES = ("pyproject.toml", "README.md", "service", "sim")


def _run(argv: list[str], *, cwd: Path, env: dict[str, str], timeout_s: float = 300) -> subprocess.CompletedProcess:
    proc = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout_s)
    assert proc.returncode == 0, f"{argv} exited {proc.returncode}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def _clean_env(home: Path) -> dict[str, str]:
    """No trace of the dev venv or the checkout: a PATH with the system tools, fresh user folders."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV", "UNOPUSH", "XDG"))}
    dev_bin = str(Path(sys.executable).parent)
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if p != dev_bin)
    return {**env, "XDG_DATA_HOME": str(home / "data"), "XDG_CONFIG_HOME": str(home / "config"),
            "PYTHONUNBUFFERED": "1"}


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, Path, dict[str, str]]:
    """(the fresh venv's bin folder, a working folder outside the checkout, the environment)."""
    root = tmp_path_factory.mktemp("wheel")
    env = _clean_env(root)
    src = root / "src"  # a copy: the build leaves build/ and *.egg-info where it runs
    src.mkdir()
    for name in SOURCES:
        copy = shutil.copytree if (REPO / name).is_dir() else shutil.copy2
        copy(REPO / name, src / name, **({"ignore": shutil.ignore_patterns("__pycache__")} if copy is shutil.copytree
                                        else {}))
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(root / "dist"), str(src)],
         cwd=root, env=env)
    wheel = next((root / "dist").glob("unopush-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "unopush/data/tags.json" in names and "unopush_sim/objects/X.json" in names
    _run([sys.executable, "-m", "venv", str(root / "venv")], cwd=root, env=env)
    bin_dir = root / "venv" / "bin"
    _run([str(bin_dir / "pip"), "install", "-q", "--no-compile", f"{wheel}[sim]"], cwd=root, env=env, timeout_s=480)
    work = root / "work"
    work.mkdir()
    return bin_dir, work, env


def _learn_once_a_pose_is_in(argv: list[str], *, cwd: Path, env: dict[str, str], within_s: float = 30.0) -> str:
    """The learning's stdout. `up` is ready when its processes are, which can be a moment before the sim's
    first object pose reaches the service: a goal then is refused `not_ready`, and a client sends it again."""
    deadline = time.monotonic() + within_s
    while True:
        proc = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
        if proc.returncode == 0 or '"not_ready"' not in proc.stdout or time.monotonic() > deadline:
            assert proc.returncode == 0, (
                f"{argv} exited {proc.returncode}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
            return proc.stdout
        time.sleep(0.5)


def test_the_installed_wheel_runs_the_sim_stack_and_a_goal_from_outside_the_checkout(installed):
    bin_dir, work, env = installed
    where = _run([str(bin_dir / "python"), "-c", "import unopush, unopush_sim; print(unopush.__file__)"],
                 cwd=work, env=env).stdout
    assert str(bin_dir.parent) in where and str(REPO) not in where
    assert "pytest" not in _run([str(bin_dir / "pip"), "list"], cwd=work, env=env).stdout  # no dev extras
    assert "commands:" in _run([str(bin_dir / "unopush"), "--help"], cwd=work, env=env).stdout

    endpoint, prefix = f"tcp/127.0.0.1:{free_tcp_port()}", f"uno/wheel{uuid.uuid4().hex[:6]}"
    zenoh = ["--connect", endpoint, "--prefix", prefix]
    up = ManagedProcess([str(bin_dir / "unopush"), "up", "--listen", endpoint, "--prefix", prefix, "--truth-as-pose",
                         "--no-camera"], name="up", env=env, cwd=work, ready_timeout_s=120).start()
    try:
        status = _run([str(bin_dir / "unopush"), "status", *zenoh], cwd=work, env=env).stdout
        assert "service" in status and "endpoint" in status
        learned = _learn_once_a_pose_is_in([str(bin_dir / "unopush"), "learn", *zenoh, "--pushes", "3", "--save-as",
                                            "wheel-x", "--json", "--quiet"], cwd=work, env=env)
        assert json.loads(learned.strip().splitlines()[-1])["status"] == "succeeded"
        os.kill(up.proc.pid, signal.SIGINT)
        assert up.proc.wait(30) == 0, up.output()
    finally:
        up.stop()
    data = Path(env["XDG_DATA_HOME"]) / "unopush"
    assert (data / "models" / "wheel-x.json").is_file()  # the user data folder, not the working folder
    assert not list(work.iterdir())


def test_without_pybullet_the_robot_side_commands_start_and_sim_names_its_extra(installed):
    bin_dir, work, env = installed
    _run([str(bin_dir / "pip"), "uninstall", "-q", "-y", "pybullet"], cwd=work, env=env)
    for command in ("serve", "franka", "status", "track", "up"):
        _run([str(bin_dir / "unopush"), command, "--help"], cwd=work, env=env)
    sim = subprocess.run([str(bin_dir / "unopush"), "sim", "--connect", "tcp/127.0.0.1:1"], cwd=work, env=env,
                         capture_output=True, text=True, timeout=60)
    assert sim.returncode == 2 and "pip install 'unopush[sim]'" in sim.stderr
