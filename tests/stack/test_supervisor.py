"""What the supervisor hands its children: absolute paths (resolved against the caller's working
directory), the tag map for the sidecar, the user data folder by default."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from unopush.stack import supervisor
from unopush.stack.supervisor import Stack, StackConfig
from unopush.tagmap import shipped_tag_map_path


@pytest.fixture
def started(monkeypatch, tmp_path):
    """Stack._start records each child's argv instead of running it."""
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.chdir(tmp_path)
    argvs: dict[str, list[str]] = {}
    monkeypatch.setattr(supervisor.Stack, "_start", lambda self, name, argv: argvs.setdefault(name, argv))
    fake = tmp_path / "uno-perception"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    return argvs, fake


def _option(argv: list[str], name: str) -> str:
    return argv[argv.index(name) + 1]


def test_user_paths_reach_the_children_absolute(started, tmp_path):
    argvs, fake = started
    Stack(StackConfig(object="objs/my.json", perception_binary=fake, tags_file=Path("my-tags.json"),
                      store_dir=Path("store"), runs_dir=Path("records")), echo=False).start()
    assert _option(argvs["sim"], "--object-spec") == str(tmp_path / "objs" / "my.json")
    assert argvs["perception"][0] == str(fake)
    assert _option(argvs["perception"], "--tags") == str(tmp_path / "my-tags.json")
    assert _option(argvs["service"], "--store") == str(tmp_path / "store")
    assert _option(argvs["service"], "--runs") == str(tmp_path / "records")


def test_defaults_are_the_shipped_tag_map_and_the_user_data_folder(started, tmp_path):
    argvs, fake = started
    Stack(StackConfig(perception_binary=fake), echo=False).start()
    assert _option(argvs["perception"], "--tags") == str(shipped_tag_map_path())
    assert "--truth-as-pose" not in argvs["sim"]
    assert _option(argvs["service"], "--store") == str(tmp_path / "data" / "unopush" / "models")
    assert _option(argvs["service"], "--runs") == str(tmp_path / "data" / "unopush" / "runs")


def test_a_second_interrupt_during_stop_still_kills_every_child():
    """Ctrl-C (or SIGTERM) while stop waits for the first child: the others are killed, not orphaned."""
    stack = Stack(StackConfig(), echo=False)
    stack.children = [supervisor.Child(name, ["sleep", "60"], echo=False) for name in ("router", "sim", "service")]
    procs = [child.proc for child in stack.children]
    service = stack.children[-1]

    def interrupted(timeout=None):
        raise KeyboardInterrupt

    service.proc.wait = interrupted  # the first child stop waits for
    with pytest.raises(KeyboardInterrupt):
        stack.stop()
    for proc in procs:
        assert subprocess.Popen.wait(proc, 5) is not None  # every one is gone
    assert stack.children == []
