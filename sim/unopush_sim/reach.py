"""`unopush bench reach [--json] [--rod-m 0.15] [--base-x -0.5]`: where the simulated Panda's pusher
tip can go, to choose the workspace polygon (unopush_sim.config.REACH_WORKSPACE).

For rows y = 0, 0.1, 0.2, 0.25, 0.3 m it walks the tip by IK from home (in 60 steps, since the IK
starts from the current joints as a real motion would) to x = -0.40 ... 0.34 m at push height and at
the retract height, and reports per row the smallest and largest x reached within 1 mm at both.
The last stdout line is one JSON object ``{"bench": "reach", "rod_m":…, "base_x_m":…, "rows": […]}``.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace

import numpy as np

TOL_M = 1e-3
X_GRID = np.round(np.arange(-0.40, 0.35, 0.02), 2)
Y_ROWS = (0.0, 0.1, 0.2, 0.25, 0.3)


def reaches(sc, x: float, y: float) -> bool:
    """Whether the tip, walked by IK from home, gets within 1 mm of (x, y) at push and retract height."""
    import pybullet as p

    home = sc.home()
    for z in (sc.cfg.push_height_m, sc.cfg.push_height_m + sc.cfg.retract_m):
        sc.reset_arm(home)
        target = np.array([x, y, z])
        for q in np.linspace(home, target, 60):
            sc._ik(q)
        tip = p.getLinkState(sc.robot, sc.tip_link, computeForwardKinematics=1, physicsClientId=sc.cid)[4]
        if np.linalg.norm(np.array(tip) - target) > TOL_M:
            return False
    return True


def reach(rod_m: float, base_x_m: float) -> list[dict]:
    from unopush_sim.config import SceneConfig
    from unopush_sim.scene import Scene

    sc = Scene(replace(SceneConfig(), pusher_length_m=rod_m, panda_base_xy=(base_x_m, 0.0)))
    rows = []
    try:
        for y in Y_ROWS:
            ok = [float(x) for x in X_GRID if reaches(sc, float(x), y)]
            rows.append({"y_m": y, "x_min_m": min(ok) if ok else None, "x_max_m": max(ok) if ok else None})
    finally:
        sc.close()
    return rows


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="unopush bench reach", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--rod-m", type=float, default=0.15, help="pusher rod length below the hand (m)")
    ap.add_argument("--base-x", type=float, default=-0.50, help="Panda base x in the table frame (m)")
    a = ap.parse_args(argv)
    rows = reach(a.rod_m, a.base_x)
    if not a.json:
        for r in rows:
            print(f"y = {r['y_m']:.2f} m: x in [{r['x_min_m']}, {r['x_max_m']}] m", file=sys.stderr)
    print(json.dumps({"bench": "reach", "rod_m": a.rod_m, "base_x_m": a.base_x, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
