"""The `unopush` command line: every sub-command's --help prints its usage and exits 0 without starting
anything, an unknown option exits 2 before anything runs, older option spellings still work, and with
--json an error is one JSON object on stdout."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import zenoh
from unopush.cli import main
from unopush.client.track import build_parser, goal_from_args
from unopush.transport.session import free_tcp_port

from tests.support.processes import BIN

# every sub-command, with the arguments it needs to get as far as its option parsing
COMMANDS = [
    ["bench"], ["bench", "mpc"], ["bench", "tick"], ["bench", "precision"], ["bench", "sim"], ["bench", "reach"],
    ["bench", "perception"], ["study"], ["study", "sim"], ["study", "synthetic"],
    ["sim"], ["sim", "reset"], ["sim", "truth"], ["franka"], ["router"], ["serve"], ["up"], ["demo"],
    ["track"], ["track", "circle"], ["track", "square"], ["track", "letter"], ["track", "waypoints"],
    ["learn"], ["status"], ["cancel"], ["models"], ["objects"], ["objects", "random"],
    ["objects", "add"],
]
# commands whose own required arguments are given, so that only the unknown option is wrong
WITH_REQUIRED = {("sim", "reset"): ["--object", "A"], ("franka",): ["--host", "h"], ("learn",): ["--save-as", "m"],
                 ("models",): ["list"], ("objects", "random"): ["--out", "o"],
                 ("objects", "add"): ["spec.json"], ("track", "letter"): ["R"],
                 ("track", "waypoints"): ["--file", "w.csv"]}


class Started(AssertionError):
    """Something ran that --help or a bad option must not run."""


def _refuse(what: str):
    def refuse(*args, **kwargs):
        raise Started(what)
    return refuse


@pytest.fixture
def nothing_starts(monkeypatch):
    """Every way a command starts work raises Started: Zenoh sessions, child processes, the bench and
    study bodies."""
    import unopush.bench.mpc
    import unopush.bench.perception
    import unopush.bench.precision
    import unopush.bench.study
    import unopush.bench.study_sim
    import unopush.bench.tick
    import unopush_sim.bench
    import unopush_sim.reach

    monkeypatch.setattr(zenoh, "open", _refuse("a Zenoh session"))
    monkeypatch.setattr(subprocess.Popen, "__init__", _refuse("a child process"))
    for module, name in [(unopush.bench.mpc, "main"), (unopush.bench.tick, "main"),
                         (unopush.bench.perception, "main"), (unopush.bench.precision, "_fits"),
                         (unopush_sim.bench, "bench_physics"), (unopush_sim.reach, "reach"),
                         (unopush.bench.study, "run_study"), (unopush.bench.study_sim, "run")]:
        monkeypatch.setattr(module, name, _refuse(f"{module.__name__}.{name}"))


def run(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_help_prints_usage_and_starts_nothing(command, nothing_starts, capsys):
    assert run([*command, "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: unopush " + command[0]), out


@pytest.mark.parametrize("command", [c for c in COMMANDS if c not in (["bench"], ["study"], ["track"])], ids=" ".join)
def test_an_unknown_option_exits_2_before_anything_runs(command, nothing_starts, capsys):
    extra = WITH_REQUIRED.get(tuple(command), [])
    assert run([*command, *extra, "--no-such-option"]) == 2
    assert "--no-such-option" in capsys.readouterr().err


def test_top_level_help_and_unknown_command(capsys):
    assert run(["--help"]) == 0
    assert "track" in capsys.readouterr().out
    assert run(["no-such-command"]) == 2


def test_older_spellings_are_hidden_aliases_of_the_words():
    p = build_parser()
    old = goal_from_args(p.parse_args(["circle", "--radius", "0.1", "--L", "5", "--Q", "7", "--speed", "0.04",
                                       "--timeout", "9", "--goal-id", "g1"]))
    new = goal_from_args(p.parse_args(["circle", "--radius-m", "0.1", "--horizon", "5", "--samples", "7",
                                       "--speed-mps", "0.04", "--timeout-s", "9", "--goal-id", "g1"]))
    assert old == new
    assert (new.mpc.horizon, new.mpc.samples, new.speed_mps, new.reference.radius_m) == (5, 7, 0.04, 0.1)
    usage = p._subparsers._group_actions[0].choices["circle"].format_help()
    assert "--horizon" in usage and "--L" not in usage and "--radius " not in usage


def test_study_synthetic_reads_old_and_new_spellings_alike(monkeypatch, capsys):
    import unopush.bench.study as study

    calls = []
    monkeypatch.setattr(study, "run_study", lambda *a, **kw: calls.append((a, kw)) or {"study": "synthetic"})
    assert study.main(["synthetic", "--Q", "10,20", "--L", "5", "--N", "4", "--forget-radius", "0.2", "--json"]) == 0
    assert study.main(["synthetic", "--samples", "10,20", "--horizon", "5", "--pushes", "4",
                       "--forget-radius-rad", "0.2", "--json"]) == 0
    assert len(calls) == 2 and calls[0][0] == calls[1][0] and calls[0][1]["tracker_cfg"] == calls[1][1]["tracker_cfg"]
    assert calls[0][0][2:6] == ([10, 20], [5], [0, 1, 2], 4)


def test_bench_options_reach_the_bench_in_the_form_it_reads():
    from unopush.bench.cli import _perception, _tick

    assert _perception(["--rate", "30", "--frames", "5", "--json", "--", "--threads", "2"]) == [
        "--frames", "5", "--rate", "30.0", "--json", "--", "--threads", "2"]
    assert _tick(["--quick", "--refits", "3"]) == ["--quick", "--refits", "3"]


def test_json_usage_error_is_one_json_object_on_stdout(capsys):
    assert run(["status", "--json", "--timeout-s", "soon"]) == 2
    err = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert err["code"] == "usage" and "--timeout-s" in err["error"]


@pytest.mark.integration
def test_json_error_without_a_router_is_short_and_on_stdout():
    """A subprocess, as a user runs it: no Rust source path, exit 3, the error as JSON on stdout."""
    out = subprocess.run([str(BIN / "unopush"), "status", "--json", "-e", f"tcp/127.0.0.1:{free_tcp_port()}"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 3, out
    err = json.loads(out.stdout.strip().splitlines()[-1])
    assert err["code"] == "unreachable" and "is the router running" in err["error"]
    assert ".rs:" not in out.stdout + out.stderr and "Traceback" not in out.stderr


def test_plain_errors_go_to_stderr_without_rust_paths(capsys):
    assert run(["cancel", "--cfg", 'mode:"bogus"']) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("error: --cfg mode:\"bogus\": unknown variant 'bogus'")
    assert ".rs:" not in captured.err


def test_the_module_entry_point_runs(tmp_path):
    out = subprocess.run([sys.executable, "-m", "unopush.cli", "track", "--help"], capture_output=True, text=True,
                         timeout=60, cwd=tmp_path)
    assert out.returncode == 0 and "circle" in out.stdout
