"""`unopush camera` and `unopush calibrate` through the top-level CLI: help, and usage errors exit 2."""

from __future__ import annotations

import pytest
from unopush.cli import main


def run(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


@pytest.mark.parametrize("command", [["camera"], ["calibrate"], ["calibrate", "capture"], ["calibrate", "intrinsics"],
                                     ["calibrate", "table"], ["calibrate", "robot"]], ids=" ".join)
def test_help(command, capsys):
    assert run([*command, "--help"]) == 0
    assert capsys.readouterr().out.startswith("usage: unopush " + " ".join(command))


def test_usage_errors_exit_2(capsys):
    assert run(["camera", "--intrinsics", "c.yaml"]) == 2  # no source
    assert "one of the arguments --device --video --folder --realsense is required" in capsys.readouterr().err
    assert run(["camera", "--folder", "a", "--video", "b", "--intrinsics", "c.yaml"]) == 2
    assert run(["camera", "--folder", "a", "--table", "t.json"]) == 2
    assert "--table needs --intrinsics" in capsys.readouterr().err
    assert run(["calibrate", "robot", "--out", "o.json"]) == 2
    assert run(["calibrate", "intrinsics", "x", "--board", "charuco", "--cols", "5", "--rows", "4",
                "--square-m", "0.03", "--out", "o.yaml"]) == 2  # no marker size
    assert "marker_m" in capsys.readouterr().err
