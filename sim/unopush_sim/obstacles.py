"""Loose obstacles: extra dynamic bodies on the table that the pushed object (or the pusher) bumps into.

Given as ``unopush sim --obstacle SHAPE@X,Y,THETA`` (repeatable; parsed by ``obstacle_spec.py``), an
obstacle's shape goes through the object spec machinery (``spec.parse_spec``: parts, mass, support
points and pressure weights), so it gets the same isotropic table friction as the pushed object
(``friction.py``, applied each step); it carries no tag, is not tracked and is not the object of
``sim/truth``. Its contacts with the object and the pusher are Bullet's, frictionless (lateral
friction 0, as the object's). A cylinder obstacle collides as Bullet's cylinder (the object's
inscribed-prism and proxy tricks are for exact isotropy of the *pushed* object only).

Every reset puts the obstacles back at their poses, at rest. After each step the first contact of the
object with each obstacle since the reset is noted (its sim time, the clock of the poses' ``stamp_s``):
the studies read it from the sim's status (``detail.obstacles``) to measure how far the object was
knocked off its path after it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from unopush_sim import spec as specs
from unopush_sim.friction import friction_wrench, support_world
from unopush_sim.obstacle_spec import ObstacleSpec


def _kind(part: specs.PartSpec) -> int:
    return {"box": p.GEOM_BOX, "cylinder": p.GEOM_CYLINDER}.get(part.kind, p.GEOM_MESH)


@dataclass
class _Body:
    spec: ObstacleSpec
    body: int
    com_local: np.ndarray
    izz: float
    first_contact_s: float | None = None
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)


class Obstacles:
    """The obstacle bodies of one PyBullet client (owned by the scene's thread)."""

    def __init__(self, cid: int, obstacles: tuple[ObstacleSpec, ...], dt: float):
        self.cid, self.dt = cid, dt
        self.bodies = [self._create(o) for o in obstacles]
        self.reset()

    def _create(self, o: ObstacleSpec) -> _Body:
        c, s = self.cid, o.spec
        com = np.array(s.com_offset_m)
        frames = [list(np.array(pt.offset_m) - com) for pt in s.parts]
        orns = [p.getQuaternionFromEuler([0, 0, pt.yaw_rad]) for pt in s.parts]
        kw = dict(radii=[pt.size_m[0] / 2 for pt in s.parts],
                  halfExtents=[[v / 2 for v in pt.size_m] for pt in s.parts],
                  lengths=[pt.size_m[2] for pt in s.parts], fileNames=[pt.mesh_file or "" for pt in s.parts],
                  meshScales=[list(pt.mesh_scale) for pt in s.parts], physicsClientId=c)
        kinds = [_kind(pt) for pt in s.parts]
        col = p.createCollisionShapeArray(kinds, collisionFramePositions=frames, collisionFrameOrientations=orns, **kw)
        vis = p.createVisualShapeArray(kinds, rgbaColors=[list(pt.color) for pt in s.parts],
                                       visualFramePositions=frames, visualFrameOrientations=orns, **kw)
        body = p.createMultiBody(s.mass_kg, col, vis, [0, 0, -1], physicsClientId=c)
        p.changeDynamics(body, -1, lateralFriction=0.0, spinningFriction=0.0, rollingFriction=0.0, restitution=0.0,
                         linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        izz = float(p.getDynamicsInfo(body, -1, physicsClientId=c)[2][2])
        return _Body(o, body, com, izz)

    def reset(self) -> None:
        """Every obstacle at its pose, at rest, not yet touched."""
        for b in self.bodies:
            x, y, th = b.spec.pose
            cx, cy = _rot(th) @ b.com_local[:2]
            p.resetBasePositionAndOrientation(b.body, [x + cx, y + cy, b.com_local[2] + 1e-4],
                                              p.getQuaternionFromEuler([0, 0, th]), physicsClientId=self.cid)
            p.resetBaseVelocity(b.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.cid)
            b.first_contact_s, b.pose = None, b.spec.pose

    def apply_friction(self) -> None:
        """The isotropic table friction of each obstacle's pressure distribution for the coming step."""
        c = self.cid
        for b in self.bodies:
            s = b.spec.spec
            pos, orn = p.getBasePositionAndOrientation(b.body, physicsClientId=c)
            lin, ang = p.getBaseVelocity(b.body, physicsClientId=c)
            th = p.getEulerFromQuaternion(orn)[2]
            com_xy = np.array(pos[:2])
            pts = support_world(com_xy - _rot(th) @ b.com_local[:2], th, s.support_xy)
            w = friction_wrench(points_xy=pts, weights=s.support_w, mu=np.full(len(pts), s.friction.table_mu),
                                com_xy=com_xy, v_com_xy=np.array(lin[:2]), omega_z=ang[2], mass=s.mass_kg, izz=b.izz,
                                dt=self.dt, v_reg=s.friction.v_reg_mps)
            p.applyExternalForce(b.body, -1, [w.force_xy[0], w.force_xy[1], 0.0], list(pos), p.WORLD_FRAME,
                                 physicsClientId=c)
            p.applyExternalTorque(b.body, -1, [0.0, 0.0, w.torque_z], p.WORLD_FRAME, physicsClientId=c)

    def after_step(self, object_body: int | None, sim_time_s: float) -> None:
        """Note each obstacle's pose and the first contact of the object with it."""
        c = self.cid
        for b in self.bodies:
            pos, orn = p.getBasePositionAndOrientation(b.body, physicsClientId=c)
            th = p.getEulerFromQuaternion(orn)[2]
            ox, oy = np.array(pos[:2]) - _rot(th) @ b.com_local[:2]
            b.pose = (float(ox), float(oy), float(th))
            if b.first_contact_s is None and object_body is not None and \
                    p.getContactPoints(bodyA=object_body, bodyB=b.body, physicsClientId=c):
                b.first_contact_s = sim_time_s

    def summary(self) -> list[dict]:
        """Plain values only (safe to read from another thread): the sim's status ``detail.obstacles``."""
        out = []
        for b in self.bodies:
            x0, y0, _ = b.spec.pose
            out.append({"obstacle": b.spec.text, "pose": [round(v, 5) for v in b.pose],
                        "moved_m": round(math.hypot(b.pose[0] - x0, b.pose[1] - y0), 5),
                        "first_contact_s": b.first_contact_s})
        return out


def _rot(th: float) -> np.ndarray:
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, -s], [s, c]])
