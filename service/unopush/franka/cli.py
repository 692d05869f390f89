"""`unopush franka --host HOST [-e ROUTER] [--prefix PREFIX] [--franka-config FILE] [...]`: serve the
robot contract for a Franka arm through franky-control (libfranka). Prints ``READY franka <prefix>``
when it serves; SIGINT/SIGTERM stop the arm first, then exit.

Zenoh options as every command (docs/client.md); ``-c/--config`` names a Zenoh config file, and an
older ``--config franka.json`` is still read as ``--franka-config``.

Exit codes: 0 clean stop, 2 invalid configuration, 3 no Zenoh router."""

from __future__ import annotations

import argparse
import logging
import sys
from dataclasses import fields

from unopush.client.options import Parser, add_log_level, add_zenoh, component_config, prefix_of, zenoh_config
from unopush.endpoint.process import serve_until_signal
from unopush.errors import ConfigError
from unopush.transport.session import ZenohConfig, set_process_options


def parser() -> argparse.ArgumentParser:
    ap = Parser(prog="unopush franka", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--host", required=True, help="robot FCI address (or a franky-sim loopback address)")
    add_zenoh(ap)
    ap.add_argument("--franka-config", metavar="FILE", help="JSON file with FrankaConfig fields (docs/franka.md)")
    ap.add_argument("--table-pose", nargs=4, type=float, metavar=("X", "Y", "Z", "YAW"),
                    help="table frame in the robot base frame (m, m, m, rad)")
    ap.add_argument("--push-height-m", type=float)
    ap.add_argument("--speed-limit-mps", type=float)
    ap.add_argument("--command-timeout-s", type=float, help="wall time without a command while moving (0: off)")
    ap.add_argument("--relative-dynamics-factor", type=float)
    add_log_level(ap, "WARNING")
    return ap


def main(argv: list[str]) -> int:
    a = parser().parse_args(argv)
    logging.basicConfig(level=a.log_level, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    from unopush.franka.config import FrankaConfig, TablePose, load_config

    a.zenoh_config, a.franka_config = component_config(a.zenoh_config, a.franka_config,
                                                       {f.name for f in fields(FrankaConfig)}, "--franka-config")
    try:
        zenoh = zenoh_config(a)
        zenoh.to_zenoh()  # refuse bad Zenoh options before the robot is touched
        cfg = load_config(a.franka_config, host=a.host, connect=_connect(zenoh), prefix=prefix_of(a, default=None),
                          table_pose=TablePose(*a.table_pose) if a.table_pose else None,
                          push_height_m=a.push_height_m, speed_limit_mps=a.speed_limit_mps,
                          command_timeout_s=a.command_timeout_s, relative_dynamics_factor=a.relative_dynamics_factor)
    except ConfigError as exc:
        print(f"unopush franka: invalid configuration: {exc}", file=sys.stderr)
        return 2
    from unopush.franka.bridge import FrankaBridge  # Zenoh (and franky, on the robot thread) only when serving

    set_process_options(zenoh)  # the bridge's session takes every Zenoh option given here
    bridge = FrankaBridge(cfg)

    def announce() -> None:
        if not bridge.connected:
            print(f"unopush franka: robot {cfg.host} not reachable yet ({bridge.fault}); retrying", flush=True)

    return serve_until_signal("franka", bridge, f"READY franka {cfg.prefix}",
                              lambda: bridge.thread is not None and bridge.thread.is_alive(), announce)


def _connect(zenoh: ZenohConfig) -> str | None:
    """The bridge's endpoints: -e or UNOPUSH_CONNECT; else "" with a Zenoh config file (its endpoints
    apply); else None (those of --franka-config, or the default)."""
    if zenoh.connect:
        return ",".join(zenoh.connect)
    return "" if zenoh.config_file else None
