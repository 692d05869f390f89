"""The service's typed configuration: defaults, file and overrides, and clear errors."""

import json
import re
from pathlib import Path

import pytest
from unopush.core import trajectories
from unopush.core.controller_config import ControllerConfig
from unopush.core.dataset import PushDataset
from unopush.core.execution import ExecutionConfig
from unopush.core.mpc import MPCConfig
from unopush.core.session import TrackerConfig
from unopush.errors import ConfigError
from unopush.protocol import Goal
from unopush.service.config import SET_PER_GOAL, load_config
from unopush.service.goal_config import goal_controller

REPO = Path(__file__).resolve().parents[2]
GOAL = Goal.model_validate({"schema": 1, "goal_id": "g1", "reference": {"kind": "circle", "radius_m": 0.15}})


class StubModels:
    """All a Tracker needs at construction: a data set to copy."""

    def __init__(self):
        self.dataset = PushDataset()


def write(tmp_path, data) -> Path:
    path = tmp_path / "service.json"
    path.write_text(json.dumps(data))
    return path


def test_defaults_file_and_overrides(tmp_path):
    assert load_config().loop.rollout_precision == "float32"
    path = write(tmp_path, {"loop": {"rate_hz": 10, "rollout_precision": "float64"}})
    cfg = load_config(path, {"loop": {"rate_hz": 25.0}})
    assert cfg.loop.rollout_precision == "float64" and cfg.loop.rate_hz == 25.0
    assert isinstance(load_config(path).loop.rate_hz, float)


@pytest.mark.parametrize("data, message", [
    ({"loop": {"rollout_precision": "float16"}}, "loop.rollout_precision"),
    ({"loop": {"clock": "sundial"}}, "loop.clock: expected one of 'wall', 'lockstep'"),
    ({"loop": {"rate_hz": "fast"}}, "loop.rate_hz"),
    ({"loop": {"no_such_option": 1}}, "loop.no_such_option: unknown option"),
    ({"loop": 3}, "loop: must be an object"),
    ({"controller": {"tracker": {"no_such_option": 1}}}, "controller.tracker.no_such_option: unknown option"),
    ({"controller": {"mpc": {"lookahead": "2"}}}, "controller.mpc.lookahead: expected an integer"),
    ({"controller": {"mpc": {"cost": "cheap"}}}, "controller.mpc.cost: expected one of"),
    ({"controller": {"planner": {}}}, "controller.planner: unknown option"),
    ({"controller": []}, "controller: must be an object"),
])
def test_bad_options_name_the_field(tmp_path, data, message):
    with pytest.raises(ConfigError, match=message):
        load_config(write(tmp_path, data))


def test_the_controller_section_defaults_to_the_core_configs():
    assert load_config().controller == ControllerConfig(MPCConfig(), ExecutionConfig(), TrackerConfig())


def test_controller_options_reach_the_goals_tracker_and_explorer(tmp_path):
    path = write(tmp_path, {"controller": {"tracker": {"goal_tolerance_m": 0.006, "update_epsilon": None},
                                           "mpc": {"lookahead": 1, "cost": "paper"},
                                           "execution": {"push_distance_m": 0.004}}})
    cfg = load_config(path)
    assert cfg.controller.tracker.update_epsilon is None
    controller = goal_controller(GOAL, cfg, workspace=None)
    tracker = controller.tracker(StubModels(), trajectories.circle(0.1), True, controller.rng())
    assert tracker.cfg.goal_tolerance_m == 0.006 and tracker.cfg.update_epsilon is None
    assert tracker.mpc_cfg.lookahead == 1 and tracker.mpc_cfg.cost == "paper"
    assert tracker.exec.cfg.push_distance_m == 0.004
    assert controller.explorer(3, controller.rng()).exec.cfg.push_distance_m == 0.004


@pytest.mark.parametrize("dotted", sorted(SET_PER_GOAL))
def test_options_every_goal_sets_are_refused_with_what_sets_them(tmp_path, dotted):
    section, group, key = dotted.split(".")
    with pytest.raises(ConfigError, match=re.escape(f"{dotted}: not a service option, set by {SET_PER_GOAL[dotted]}")):
        load_config(write(tmp_path, {section: {group: {key: None}}}))
    with pytest.raises(ConfigError, match=dotted):
        load_config(None, {section: {group: {key: 1}}})


def test_the_deployed_config_loads():
    cfg = load_config(REPO / "deploy" / "service.json")
    assert cfg.controller == ControllerConfig()  # it spells out defaults only
    assert cfg.zenoh.user == "service"
