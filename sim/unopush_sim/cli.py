"""`unopush sim ...`: serve the PyBullet endpoint, or the small scene clients `reset` and `truth`.

Exit codes of the clients: 0 success, 1 refused (the reason is printed), 3 no simulator answered.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from dataclasses import replace
from pathlib import Path

from unopush.client.options import Parser, add_log_level, add_zenoh, prefix_of, zenoh_config
from unopush.endpoint.process import serve_until_signal
from unopush.errors import ConfigError, SpecError, TransportError
from unopush.protocol import Keys, SimReset, SimResetReply, TruthPose, decode
from unopush.transport.session import open_session, set_process_options

from unopush_sim import spec as specs
from unopush_sim.config import ENV_RENDERER, RENDERER_CHOICES, WORKSPACES, CameraConfig, SceneConfig, SimConfig
from unopush_sim.obstacle_spec import parse_obstacle
from unopush_sim.placement import placement_reason
from unopush_sim.tool import parse_tool, tool_problem

EXIT_OK, EXIT_REFUSED, EXIT_NO_SIM = 0, 1, 3
QUERY_TIMEOUT_S = 10.0


def serve_parser() -> argparse.ArgumentParser:
    d = SimConfig()
    ap = Parser(prog="unopush sim", description="PyBullet endpoint: Panda pusher, object, top camera.",
                epilog="Scene clients: `unopush sim reset --help`, `unopush sim truth --help`.")
    add_zenoh(ap)
    obj = ap.add_mutually_exclusive_group()
    obj.add_argument("--object", help=f"built-in object ({', '.join(specs.builtin_names())}), default X")
    obj.add_argument("--object-spec", help="object spec JSON file (docs/objects.md)")
    ap.add_argument("--pose", nargs=3, type=float, metavar=("X", "Y", "THETA"), default=list(d.pose),
                    help="initial object pose in the table frame (m, m, rad)")
    ap.add_argument("--seed", type=int, default=d.seed)
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", dest="mode", action="store_const", const="lockstep",
                      help="advance one tick per ClockAck (default)")
    mode.add_argument("--realtime", dest="mode", action="store_const", const="realtime",
                      help="pace physics with the wall clock")
    ap.add_argument("--tick-s", type=float, default=d.tick_s, help="lockstep tick of sim time (s)")
    ap.add_argument("--lockstep-timeout-s", type=float, default=d.lockstep_timeout_s,
                    help="no lease holder: re-announce an unacknowledged tick after this wall time, "
                    "without physics (0: free running, physics without acks)")
    ap.add_argument("--lockstep-holder-timeout-s", type=float, default=d.lockstep_holder_timeout_s,
                    help="the same while a client holds the lease (default %(default)s s)")
    ap.add_argument("--camera-hz", type=float, default=d.camera_hz, help="realtime frame rate")
    ap.add_argument("--camera-width", type=int, default=CameraConfig().width)
    ap.add_argument("--camera-height", type=int, default=CameraConfig().height)
    ap.add_argument("--encoding", choices=["mono8", "rgb8"], default=CameraConfig().encoding)
    ap.add_argument("--no-camera", action="store_true", help="do not render (with --truth-as-pose for fast studies)")
    ap.add_argument("--renderer", choices=RENDERER_CHOICES,
                    default=os.environ.get(ENV_RENDERER) or SceneConfig().renderer,
                    help="camera rasteriser: PyBullet's EGL plugin when it loads, else the CPU TinyRenderer (auto), "
                    f"or either one forced (default %(default)s; the environment's {ENV_RENDERER} sets it)")
    ap.add_argument("--truth-as-pose", action="store_true",
                    help="debug: publish ground truth as ObjectPose(source=truth) at every frame time")
    ap.add_argument("--speed-limit-mps", type=float, default=d.speed_limit_mps)
    ap.add_argument("--command-timeout-s", type=float, default=d.command_timeout_s,
                    help="sim time without an accepted command while moving before a stop (0: off)")
    ap.add_argument("--arm-visible", action="store_true", help="draw the Panda in the camera image")
    ap.add_argument("--workspace", choices=sorted(WORKSPACES), default="reach",
                    help="where the pusher may go: the polygon of the arm's measured reach (default) or the "
                    "former rectangle x in [-0.22, 0.18], y in [-0.30, 0.30] m")
    ap.add_argument("--obstacle", action="append", default=[], metavar="SHAPE@X,Y,THETA",
                    help="a loose obstacle (repeatable): box:SXxSYxSZ[:MASS_KG], cylinder:DxH[:MASS_KG] or an "
                    "object name / spec file, at a pose in the table frame (m, m, rad); no tag, not tracked")
    ap.add_argument("--tool", metavar="box:SXxSYxSZ|cylinder:DxH[@DX,DY,YAW]",
                    help="a tool fixed at the pusher tip (m; placement in the table frame), unknown to the service")
    add_log_level(ap, "WARNING")
    ap.set_defaults(mode="lockstep")
    return ap


def config_from_args(a: argparse.Namespace) -> SimConfig:
    d = SimConfig()
    cam = replace(CameraConfig(), width=a.camera_width, height=a.camera_height, encoding=a.encoding)
    # without frames no GL context: --no-camera keeps PyBullet's own renderer, which draws nothing then
    scene = replace(SceneConfig(), camera=cam, arm_visible=a.arm_visible, workspace=WORKSPACES[a.workspace],
                    obstacles=tuple(parse_obstacle(o) for o in a.obstacle),
                    tool=parse_tool(a.tool) if a.tool else None, renderer="tiny" if a.no_camera else a.renderer)
    return replace(d, connect=",".join(zenoh_config(a).endpoints), prefix=prefix_of(a),
                   object=a.object_spec or a.object or d.object, pose=tuple(a.pose), seed=a.seed, mode=a.mode,
                   tick_s=a.tick_s,
                   lockstep_timeout_s=a.lockstep_timeout_s, lockstep_holder_timeout_s=a.lockstep_holder_timeout_s,
                   camera_hz=a.camera_hz, camera=not a.no_camera,
                   truth_as_pose=a.truth_as_pose, speed_limit_mps=a.speed_limit_mps,
                   command_timeout_s=a.command_timeout_s, scene=scene)


def serve(argv: list[str]) -> int:
    a = serve_parser().parse_args(argv)
    logging.basicConfig(level=a.log_level, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    if a.tick_s <= 0 or a.camera_width <= 0 or a.camera_height <= 0 or a.camera_hz <= 0:
        print("unopush sim: --tick-s, --camera-hz and the camera size must be positive", file=sys.stderr)
        return 2
    if a.renderer not in RENDERER_CHOICES:  # argparse does not check a default taken from the environment
        print(f"unopush sim: {ENV_RENDERER}={a.renderer!r} is not one of {', '.join(RENDERER_CHOICES)}",
              file=sys.stderr)
        return 2
    try:
        zenoh_config(a).to_zenoh()  # refuse bad Zenoh options before PyBullet starts
    except ConfigError as exc:
        print(f"unopush sim: invalid Zenoh configuration: {exc}", file=sys.stderr)
        return 2
    try:
        cfg = config_from_args(a)
    except SpecError as exc:
        print(f"unopush sim: invalid --obstacle or --tool: {exc}", file=sys.stderr)
        return 2
    if cfg.scene.tool is not None and (why := tool_problem(cfg.scene.tool, cfg.scene.push_height_m)):
        print(f"unopush sim: invalid --tool: {why}", file=sys.stderr)
        return 2
    try:
        spec = specs.load_spec_file(a.object_spec) if a.object_spec else specs.resolve(cfg.object)
    except SpecError as exc:
        print(f"unopush sim: invalid object spec: {exc}", file=sys.stderr)
        return 2
    why = placement_reason(spec, cfg.pose, cfg.scene.workspace, cfg.scene)
    if why:
        print(f"unopush sim: invalid --pose: {why}", file=sys.stderr)
        return 2
    from unopush_sim.endpoint import SimEndpoint  # PyBullet and Zenoh only when serving

    set_process_options(zenoh_config(a))  # the endpoint's session takes every Zenoh option given here
    ep = SimEndpoint(cfg, spec)
    try:
        rc = serve_until_signal("sim", ep, f"READY sim {cfg.prefix}", lambda: ep.thread.is_alive())
    except ConfigError as exc:  # --renderer egl where the plugin cannot load (raised by the physics thread)
        ep.stop()
        print(f"unopush sim: {exc}", file=sys.stderr)
        return 2
    if rc != 0:
        return rc
    if ep._error is not None:
        print(f"unopush sim: physics failed: {ep._error}", file=sys.stderr)
        return 1
    return 0


def _ask_sim(a: argparse.Namespace, key: str, payload: bytes | None) -> bytes | None:
    """The first reply of the simulator on ``key``, or None after printing why there is none."""
    try:
        s = open_session(zenoh_config(a))
    except (ConfigError, TransportError) as exc:
        print(f"no simulator: {exc}")
        return None
    try:
        for reply in s.get(key, payload=payload, timeout=QUERY_TIMEOUT_S):
            if reply.ok is not None:
                return reply.ok.payload.to_bytes()
    finally:
        s.close()
    print(f"no simulator answered on {key}")
    return None


def reset_main(argv: list[str]) -> int:
    ap = Parser(prog="unopush sim reset", description="reset the simulated scene")
    add_zenoh(ap)
    ap.add_argument("--object", required=True, help="built-in name or spec JSON file")
    ap.add_argument("--pose", nargs=3, type=float, metavar=("X", "Y", "THETA"))
    ap.add_argument("--seed", type=int)
    a = ap.parse_args(argv)
    if a.object in specs.builtin_names():
        req = SimReset(object=a.object, pose=a.pose, seed=a.seed)
    else:
        try:
            data = json.loads(Path(a.object).read_text())
        except (OSError, ValueError) as exc:
            print(f"refused: file: cannot read a JSON spec from {a.object}: {exc}")
            return EXIT_REFUSED
        if not isinstance(data, dict):
            print("refused: file: a spec must be a JSON object")
            return EXIT_REFUSED
        req = SimReset(spec=data, pose=a.pose, seed=a.seed)
    raw = _ask_sim(a, Keys(prefix_of(a)).sim_reset, req.to_bytes())
    if raw is None:
        return EXIT_NO_SIM
    rep = decode(SimResetReply, raw)
    if not rep.ok:
        print(f"refused: {rep.reason}")
        return EXIT_REFUSED
    print(f"reset: object {rep.object} at pose {rep.pose}")
    return EXIT_OK


def truth_main(argv: list[str]) -> int:
    ap = Parser(prog="unopush sim truth", description="print the ground-truth object pose")
    add_zenoh(ap)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    raw = _ask_sim(a, Keys(prefix_of(a)).sim_truth, None)
    if raw is None:
        return EXIT_NO_SIM
    t = decode(TruthPose, raw)
    if a.json:
        print(json.dumps(t.to_dict()))
    else:
        print(f"{t.object}: x={t.x:.4f} m y={t.y:.4f} m theta={t.theta:.4f} rad (sim time {t.stamp_s:.3f} s)")
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "reset":
        return reset_main(argv[1:])
    if argv and argv[0] == "truth":
        return truth_main(argv[1:])
    return serve(argv)


if __name__ == "__main__":
    sys.exit(main())
