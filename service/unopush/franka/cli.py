"""`unopush franka --host HOST [--connect ROUTER] [--prefix PREFIX] [--config FILE] [...]`: serve the
robot contract for a Franka arm through franky-control (libfranka). Prints ``READY franka <prefix>``
when it serves; SIGINT/SIGTERM stop the arm first, then exit.

Exit codes: 0 clean stop, 2 invalid configuration, 3 no Zenoh router."""

from __future__ import annotations

import argparse
import logging
import sys

from unopush.endpoint.process import serve_until_signal
from unopush.errors import ConfigError
from unopush.protocol import DEFAULT_PREFIX
from unopush.transport.session import DEFAULT_ENDPOINT


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="unopush franka", description="Franka robot endpoint (franky/libfranka).")
    ap.add_argument("--host", required=True, help="robot FCI address (or a franky-sim loopback address)")
    ap.add_argument("--connect", default=DEFAULT_ENDPOINT, help="Zenoh router endpoint (default %(default)s)")
    ap.add_argument("--prefix", default=DEFAULT_PREFIX, help="key prefix (default %(default)s)")
    ap.add_argument("--config", help="JSON file with FrankaConfig fields (docs/franka.md)")
    ap.add_argument("--table-pose", nargs=4, type=float, metavar=("X", "Y", "Z", "YAW"),
                    help="table frame in the robot base frame (m, m, m, rad)")
    ap.add_argument("--push-height-m", type=float)
    ap.add_argument("--speed-limit-mps", type=float)
    ap.add_argument("--command-timeout-s", type=float, help="wall time without a command while moving (0: off)")
    ap.add_argument("--relative-dynamics-factor", type=float)
    ap.add_argument("--log-level", default="WARNING")
    return ap


def main(argv: list[str]) -> int:
    a = parser().parse_args(argv)
    logging.basicConfig(level=a.log_level.upper(), format="%(asctime)s %(name)s %(levelname)s %(message)s")
    from unopush.franka.config import TablePose, load_config

    try:
        cfg = load_config(a.config, host=a.host, connect=a.connect, prefix=a.prefix,
                          table_pose=TablePose(*a.table_pose) if a.table_pose else None,
                          push_height_m=a.push_height_m, speed_limit_mps=a.speed_limit_mps,
                          command_timeout_s=a.command_timeout_s, relative_dynamics_factor=a.relative_dynamics_factor)
    except ConfigError as exc:
        print(f"unopush franka: invalid configuration: {exc}", file=sys.stderr)
        return 2
    from unopush.franka.bridge import FrankaBridge  # Zenoh (and franky, on the robot thread) only when serving

    bridge = FrankaBridge(cfg)

    def announce() -> None:
        if not bridge.connected:
            print(f"unopush franka: robot {cfg.host} not reachable yet ({bridge.fault}); retrying", flush=True)

    return serve_until_signal("franka", bridge, f"READY franka {cfg.prefix}",
                              lambda: bridge.thread is not None and bridge.thread.is_alive(), announce)
