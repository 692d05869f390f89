"""Goal + service config → the controller settings of the goal (unopush.service.goal_config)."""

from dataclasses import replace

import numpy as np
from unopush.core.execution import ExecutionConfig
from unopush.core.mpc import MPCConfig
from unopush.core.session import TrackerConfig
from unopush.protocol import Goal
from unopush.service.config import load_config
from unopush.service.goal_config import goal_controller

WORKSPACE = ((-0.22, 0.18), (-0.3, 0.3))


def goal(**over) -> Goal:
    return Goal.model_validate({"schema": 1, "goal_id": "g1", "reference": {"kind": "circle", "radius_m": 0.15},
                                **over})


def test_defaults_give_the_configs_the_service_always_ran():
    g = goal()
    c = goal_controller(g, load_config(), WORKSPACE).config
    # what the service built before the controller section existed
    assert c.execution == replace(ExecutionConfig(), speed_mps=0.05, tick_s=1.0 / 20.0, workspace=WORKSPACE)
    assert c.mpc == replace(MPCConfig(), horizon=20, samples=50, kernel_precision="float32")
    assert c.tracker == TrackerConfig()


def test_the_goal_and_the_loop_override_the_controller_section():
    cfg = load_config(None, {"loop": {"rate_hz": 10.0, "rollout_precision": "float64"},
                             "controller": {"mpc": {"lookahead": 1}, "execution": {"lead_m": 0.001}}})
    g = goal(mpc={"horizon": 7, "samples": 3, "seed": 11}, speed_mps=0.03)
    gc = goal_controller(g, cfg, None)
    assert (gc.config.mpc.horizon, gc.config.mpc.samples, gc.config.mpc.lookahead) == (7, 3, 1)
    assert gc.config.mpc.kernel_precision == "float64"  # loop.rollout_precision is the one switch
    assert (gc.config.execution.speed_mps, gc.config.execution.tick_s) == (0.03, 0.1)
    assert gc.config.execution.lead_m == 0.001 and gc.config.execution.workspace is None
    assert gc.seed == 11
    assert gc.rng().random() == np.random.default_rng(11).random()  # the goal's one generator


def test_the_endpoints_speed_limit_caps_the_travel_speed():
    fast = load_config(None, {"controller": {"execution": {"travel_speed_mps": 0.2}}})
    assert goal_controller(goal(), fast, None, speed_limit_mps=0.25).config.execution.travel_speed_mps == 0.2
    assert goal_controller(goal(), fast, None, speed_limit_mps=0.1).config.execution.travel_speed_mps == 0.1
    assert goal_controller(goal(), fast, None).config.execution.travel_speed_mps == 0.2  # limit unknown
    # the push speed is the goal's, never raised or capped here (the goal's schema bounds it)
    assert goal_controller(goal(speed_mps=0.04), fast, None, speed_limit_mps=0.1).config.execution.speed_mps == 0.04
