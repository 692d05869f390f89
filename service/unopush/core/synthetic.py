"""SYNTHETIC push world for tests and benchmarks only (not a physics simulator).

Quasi-static, kinematic: a point-like pusher (disc of ``pusher_radius_m``) moves along a path;
where it would penetrate the object, the object moves just enough to resolve the penetration.
The motion follows an ellipsoidal limit surface about the centre of friction ``cof_body``:
twist ~ (n, m / c^2) with n the contact normal, m the moment of n about the centre of friction and
c the characteristic length. Frictionless pusher contact (the pusher slides along the surface).
Multiplicative Gaussian noise on each contact displacement, from a seeded Generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SyntheticObject:
    """Shape ``"disc"`` (radius = half_size[0]) or ``"box"`` (half sizes, m); centre of friction
    offset in the body frame (m); characteristic length of the limit surface (m)."""

    shape: str = "disc"
    half_size: tuple[float, float] = (0.05, 0.05)
    cof_body: tuple[float, float] = (0.0, 0.0)
    char_length_m: float = 0.03
    name: str = "X"


CYLINDER_X = SyntheticObject("disc", (0.05, 0.05), (0.0, 0.0), 0.03, "X")
BOX_B = SyntheticObject("box", (0.06, 0.04), (0.015, 0.005), 0.035, "B")


class SyntheticPushWorld:
    """One object and one pusher on a table. ``step(path, speed_mps, dt)`` -> (object xyt, pusher xy)."""

    def __init__(self, obj: SyntheticObject = CYLINDER_X, pose_xyt=(0.0, 0.0, 0.0),
                 pusher_xy=(0.0, -0.2), pusher_radius_m: float = 0.005, noise: float = 0.05,
                 substep_m: float = 0.0005, rng: np.random.Generator | None = None):
        self.obj = obj
        self.pose = np.array(pose_xyt, dtype=float)
        self.pusher = np.array(pusher_xy, dtype=float)
        self.rp = pusher_radius_m
        self.noise = noise
        self.substep = substep_m
        self.rng = rng if rng is not None else np.random.default_rng(0)

    # -- geometry -----------------------------------------------------------------------------
    def _closest(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """Signed clearance from pusher centre q to the object surface and the surface point."""
        x, y, t = self.pose
        c, s = math.cos(t), math.sin(t)
        bx, by = c * (q[0] - x) + s * (q[1] - y), -s * (q[0] - x) + c * (q[1] - y)
        if self.obj.shape == "disc":
            r = math.hypot(bx, by)
            a = self.obj.half_size[0]
            px, py = (bx / r * a, by / r * a) if r > 1e-12 else (a, 0.0)
            dist = r - a
        else:
            hx, hy = self.obj.half_size
            px, py = min(max(bx, -hx), hx), min(max(by, -hy), hy)
            dist = math.hypot(bx - px, by - py)
            if abs(bx) < hx and abs(by) < hy:  # inside: push out through the nearest face
                dx, dy = hx - abs(bx), hy - abs(by)
                if dx < dy:
                    px, py = math.copysign(hx, bx), by
                    dist = -dx
                else:
                    px, py = bx, math.copysign(hy, by)
                    dist = -dy
        return dist, np.array([x + c * px - s * py, y + s * px + c * py])

    def _resolve(self) -> None:
        for _ in range(3):
            dist, cp = self._closest(self.pusher)
            depth = self.rp - dist
            if depth <= 1e-9:
                return
            n = cp - self.pusher
            nn = np.hypot(*n)
            n = n / nn if nn > 1e-12 else (cp - self.pose[:2]) / max(np.hypot(*(cp - self.pose[:2])), 1e-12)
            if dist < 0:
                n = -n
            x, y, t = self.pose
            c, s = math.cos(t), math.sin(t)
            o = np.array([x + c * self.obj.cof_body[0] - s * self.obj.cof_body[1],
                          y + s * self.obj.cof_body[0] + c * self.obj.cof_body[1]])
            r = cp - o
            m = r[0] * n[1] - r[1] * n[0]
            c2 = self.obj.char_length_m**2
            k = depth / (1.0 + m * m / c2) * (1.0 + self.noise * self.rng.standard_normal())
            v, w = k * n, k * m / c2 * (1.0 + self.noise * self.rng.standard_normal())
            # rotate about the centre of friction by w and translate it by v
            p = self.pose[:2] - o
            cw, sw = math.cos(w), math.sin(w)
            newp = o + v + np.array([cw * p[0] - sw * p[1], sw * p[0] + cw * p[1]])
            self.pose = np.array([newp[0], newp[1], (t + w + math.pi) % (2 * math.pi) - math.pi])

    # -- stepping -----------------------------------------------------------------------------
    def step(self, path, speed_mps: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Move the pusher along ``path`` (K, 2) (table frame, m) from its current position at
        ``speed_mps`` for ``dt`` s (stops at the path end), pushing the object on contact."""
        budget = speed_mps * dt
        for target in np.asarray(path, dtype=float).reshape(-1, 2):
            while budget > 1e-12:
                d = target - self.pusher
                L = float(np.hypot(*d))
                if L < 1e-12:
                    break
                h = min(L, budget, self.substep)
                self.pusher = self.pusher + d / L * h
                budget -= h
                self._resolve()
            if budget <= 1e-12:
                break
        return self.pose.copy(), self.pusher.copy()


def analytic_push_dataset(n: int, rng: np.random.Generator, push_m: float = 0.004, turn_per_beta: float = 0.03):
    """A SYNTHETIC data set of n pushes for model and MPC tests and benchmarks: random controls
    (alpha uniform on the circle, beta in [-0.2, 0.2] rad) mapped by a smooth closed-form response,
    a ``push_m`` push along alpha + beta turning the object by ``turn_per_beta * beta`` rad, with
    1e-4 (m, m, rad) noise. Draws from ``rng`` (so a caller may keep using it, e.g. for the fit)."""
    from unopush.core.dataset import PushDataset

    ds = PushDataset()
    for _ in range(n):
        u = np.array([rng.uniform(0, 2 * np.pi), rng.uniform(-0.2, 0.2)])
        g = np.array([-push_m * np.cos(u.sum()), -push_m * np.sin(u.sum()), turn_per_beta * u[1]])
        ds.append(u, g + rng.normal(0, 1e-4, 3))
    return ds
