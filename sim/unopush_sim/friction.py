"""Isotropic table friction from a pressure distribution (the limit-surface model of planar pushing).

Bullet's own contact friction depends on the world orientation of the object by 10-30 degrees, so the
table and object carry no Bullet friction and each physics step this module computes the Coulomb
friction of K support points of the footprint, f_i = -mu_i m g w_i v_i / max(|v_i|, v_reg), summed into
one planar force and one torque about z. It is pure NumPy (no PyBullet) so it is testable alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from unopush_sim.spec import GRAVITY


@dataclass(frozen=True)
class FrictionWrench:
    force_xy: np.ndarray   # N, world frame, acts at the centre of mass (projected onto the table)
    torque_z: float        # N m about the vertical through the centre of mass


def support_world(origin_xy: np.ndarray, theta: float, support_xy: np.ndarray) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    return support_xy @ rot.T + origin_xy


def friction_wrench(*, points_xy: np.ndarray, weights: np.ndarray, mu: np.ndarray, com_xy: np.ndarray,
                    v_com_xy: np.ndarray, omega_z: float, mass: float, izz: float, dt: float,
                    v_reg: float) -> FrictionWrench:
    """Friction of the support points (world frame), limited so that within one step of ``dt`` it can
    at most stop the object's linear and angular velocity, never reverse them (no chatter)."""
    d = points_xy - com_xy
    v_i = v_com_xy + omega_z * np.stack([-d[:, 1], d[:, 0]], axis=1)
    speed = np.linalg.norm(v_i, axis=1)
    scale = mu * mass * GRAVITY * weights / np.maximum(speed, v_reg)
    f_i = -scale[:, None] * v_i
    force = f_i.sum(axis=0)
    torque = float(np.sum(d[:, 0] * f_i[:, 1] - d[:, 1] * f_i[:, 0]))
    # limiter: the impulse of one step may at most cancel the current twist
    fn = float(np.linalg.norm(force))
    v = float(np.linalg.norm(v_com_xy))
    if fn * dt > mass * v and fn > 0:
        force = force * (mass * v / (fn * dt))
    w = abs(omega_z)
    if abs(torque) * dt > izz * w and torque != 0:
        torque = torque * (izz * w / (abs(torque) * dt))
    return FrictionWrench(force_xy=force, torque_z=torque)
