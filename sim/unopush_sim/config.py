"""Typed configuration of the simulator endpoint: one object with units and defaults, built once in
``cli.main`` from the command line."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, get_args

from unopush.core.workspace import Workspace
from unopush.endpoint.guard import DEFAULT_WORKSPACE
from unopush.protocol import DEFAULT_PREFIX
from unopush.transport.session import DEFAULT_ENDPOINT

if TYPE_CHECKING:  # PyBullet-free here: the obstacle and tool modules are imported where they are built
    from unopush_sim.obstacles import ObstacleSpec
    from unopush_sim.tool import ToolSpec

# The simulated Panda's reach as a convex polygon (table frame, m, counter-clockwise), from
# `unopush bench reach` (tip walked by IK from home to within 1 mm at push and retract height; x on a
# 2 cm grid): the largest x reached per row y = 0: 0.26, |y| = 0.1: 0.26, 0.2: 0.24, 0.25: 0.22,
# 0.3: 0.20 m, each taken 1 cm in (the 0.25 rows then lie on the edge between 0.2 and 0.3); the -x side
# is the straight x = -0.22 of the y = 0 row (the reach curves further -x at larger |y|: a straight
# edge keeps the polygon convex). tests/sim/test_reach.py walks its vertices and edge midpoints.
REACH_WORKSPACE = Workspace.polygon([
    (-0.22, -0.30), (0.19, -0.30), (0.23, -0.20), (0.25, -0.10),
    (0.25, 0.10), (0.23, 0.20), (0.19, 0.30), (-0.22, 0.30),
])
# the former default: the rectangle inside the reach (its +x edge from the |y| = 0.3 corners)
RECTANGLE_WORKSPACE = DEFAULT_WORKSPACE
WORKSPACES = {"reach": REACH_WORKSPACE, "rectangle": RECTANGLE_WORKSPACE}
# the camera's rasteriser (render.py): the EGL plugin when it loads ("auto"), either one forced
RendererChoice = Literal["auto", "egl", "tiny"]
RENDERER_CHOICES: tuple[str, ...] = get_args(RendererChoice)
ENV_RENDERER = "UNOPUSH_SIM_RENDERER"  # the default of `unopush sim --renderer` (e.g. for studies)


@dataclass(frozen=True)
class CameraConfig:
    name: str = "top"
    # 1.0 m above the table over the reach's middle, 800 x 600: the tag of the tallest built-in (C's, 0.27 m
    # up) stays in view over the whole workspace (at 0.8 m and 640 x 480 it left the image beyond x = 0.15 m),
    # and a 5 cm tag near the table is still ~42 px wide, as before
    width: int = 800                 # px
    height: int = 600                # px
    fov_deg: float = 41.1            # vertical field of view
    eye_xyz: tuple[float, float, float] = (0.015, 0.0, 1.0)    # m, table frame, looking straight down
    up_xyz: tuple[float, float, float] = (1.0, 0.0, 0.0)       # table +x is "up" in the image
    near_m: float = 0.05
    far_m: float = 2.0
    encoding: str = "mono8"          # mono8 | rgb8


@dataclass(frozen=True)
class SceneConfig:
    physics_hz: float = 240.0
    panda_base_xy: tuple[float, float] = (-0.50, 0.0)   # m, the Panda stands on the table at the -x edge
    push_height_m: float = 0.02      # pusher tip above the table surface while pushing
    pusher_radius_m: float = 0.01
    pusher_length_m: float = 0.15    # rod below the hand
    retract_m: float = 0.10          # "safe": lift by this much above the push height
    table_size_m: tuple[float, float, float] = (1.4, 1.2, 0.05)
    table_center_x_m: float = -0.1
    arm: bool = True                 # False: a free kinematic pusher (physics-level tests)
    arm_visible: bool = False        # draw the Panda in the camera image (it can occlude the tag)
    workspace: Workspace = REACH_WORKSPACE  # where the pusher may go (table frame, m); WORKSPACES names the choices
    camera: CameraConfig = field(default_factory=CameraConfig)
    obstacles: tuple[ObstacleSpec, ...] = ()   # loose bodies on the table (obstacles.py; --obstacle)
    tool: ToolSpec | None = None     # held at the pusher tip (tool.py; --tool)
    renderer: RendererChoice = "auto"

    @property
    def dt(self) -> float:
        return 1.0 / self.physics_hz


@dataclass(frozen=True)
class SimConfig:
    connect: str = DEFAULT_ENDPOINT
    prefix: str = DEFAULT_PREFIX
    object: str = "X"                # built-in name or spec file
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int = 0
    mode: str = "lockstep"           # lockstep | realtime
    tick_s: float = 0.05             # lockstep tick of sim time
    lockstep_timeout_s: float = 1.0  # no lease holder: re-announce an unacked tick after this (no physics; 0: free run)
    lockstep_holder_timeout_s: float = 10.0  # the same while a client holds the lease (determinism under load)
    camera_hz: float = 20.0          # realtime rendering rate
    camera: bool = True              # False: no rendering (--no-camera)
    truth_as_pose: bool = False
    speed_limit_mps: float = 0.10
    command_timeout_s: float = 0.5   # sim time without an accepted command while moving -> stop (0: off)
    max_path_length_m: float = 20.0
    state_hz: float = 120.0          # ee/state rate in sim time
    truth_hz: float = 40.0           # realtime truth rate (lockstep: every tick)
    lease_token_grace_s: float = 2.0  # wall time a new holder has to show its liveliness token
    scene: SceneConfig = field(default_factory=SceneConfig)
