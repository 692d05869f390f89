"""`unopush track` and `unopush learn` options that shape the goal: `--relative translate|turn`, a
theta column in a waypoint file, `--save-as` with `--save` as its hidden older spelling."""

from __future__ import annotations

import pytest
from unopush.client import learn
from unopush.client.track import build_parser, goal_from_args


@pytest.fixture
def line_csv(tmp_path):
    path = tmp_path / "line.csv"
    path.write_text("x,y,theta\n0,0,0\n0.03,0,0.4\n")
    return str(path)


@pytest.mark.parametrize("relative, anchor", [([], None), (["--relative"], "object"),
                                              (["--relative", "turn"], "object"),
                                              (["--relative", "translate"], "object_position")])
def test_relative_says_whether_the_path_is_turned(line_csv, relative, anchor):
    goal = goal_from_args(build_parser().parse_args(["waypoints", "--file", line_csv, *relative, "--model", "m"]))
    assert goal.anchor == anchor
    assert goal.resolved_anchor() == (anchor or "table")


def test_a_theta_column_travels_in_the_goal(line_csv):
    goal = goal_from_args(build_parser().parse_args(["waypoints", "--file", line_csv, "--model", "m"]))
    assert goal.reference.points == [[0.0, 0.0, 0.0], [0.03, 0.0, 0.4]]


def test_an_unknown_relative_mode_is_a_usage_error(line_csv):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["waypoints", "--file", line_csv, "--relative", "spin"])
    assert exc.value.code == 2


@pytest.mark.parametrize("spelling", ["--save-as", "--save"])
def test_track_saves_with_either_spelling(spelling):
    goal = goal_from_args(build_parser().parse_args(["circle", spelling, "learned-x"]))
    assert goal.models.save_as == "learned-x"


def test_save_as_is_the_spelling_help_shows(capsys):
    for show_help in (lambda: build_parser().parse_args(["circle", "--help"]), lambda: learn.main(["--help"])):
        with pytest.raises(SystemExit):
            show_help()
        out = capsys.readouterr().out
        assert "--save-as NAME" in out and "--save " not in out
