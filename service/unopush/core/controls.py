"""Push controls u = (alpha, beta) and their geometry (paper Sec. III, Alg. 5).

A virtual circle of radius R is attached to the object's body frame. The pusher starts at
``P = R (cos alpha, sin alpha)`` (body frame) and moves along the unit direction
``-(cos(alpha + beta), sin(alpha + beta))``: the inward radial direction rotated by +beta.
With this sign the paper's gamma = alpha + beta - arcsin(R sin(beta) / r) puts P' exactly on the
push line through P (the other sign does not; see tests).
"""

from __future__ import annotations

import numpy as np

from unopush.core.se2 import wrap_angle

#: Default virtual circle radius (m). The paper's objects are at most about 0.1 m from centre to
#: corner; 0.12 m leaves room for a pusher of a few millimetres outside the largest of them.
VIRTUAL_RADIUS_M = 0.12


def control_distance(u_a, u_b) -> np.ndarray:
    """Euclidean distance between controls with the alpha difference wrapped (radians)."""
    u_a = np.asarray(u_a, dtype=float)
    u_b = np.asarray(u_b, dtype=float)
    return np.hypot(wrap_angle(u_a[..., 0] - u_b[..., 0]), u_a[..., 1] - u_b[..., 1])


def start_point(u, radius_m: float = VIRTUAL_RADIUS_M) -> np.ndarray:
    """Body-frame start point P = R (cos alpha, sin alpha), metres."""
    u = np.asarray(u, dtype=float)
    return radius_m * np.stack([np.cos(u[..., 0]), np.sin(u[..., 0])], axis=-1)


def circle_entry_s(b, c):
    """Where a line ``p + s d`` (unit d) first meets a circle about the origin: the smaller root of
    ``s^2 + 2 b s + c = 0`` with ``b = p . d`` and ``c = |p|^2 - r^2``; NaN where the line misses it.
    Scalars or arrays; the callers pass ``c`` as they know it (``R^2 - r^2`` for p on the circle R)."""
    disc = np.asarray(b * b - c)
    return np.where(disc >= 0.0, -b - np.sqrt(np.maximum(disc, 0.0)), np.nan)


def push_direction(u) -> np.ndarray:
    """Body-frame unit push direction -(cos(alpha + beta), sin(alpha + beta))."""
    u = np.asarray(u, dtype=float)
    a = u[..., 0] + u[..., 1]
    return -np.stack([np.cos(a), np.sin(a)], axis=-1)


def smoothed_start(u_prev, u, r: float, radius_m: float = VIRTUAL_RADIUS_M,
                   sigma: float = 0.3, min_r: float = 1e-6) -> np.ndarray | None:
    """Alg. 5: body-frame point P' from which to push along ``push_direction(u)``, or None.

    ``r`` is the current pusher-to-object-centre distance (m). Returns None (= execute normally,
    via P) when there is no previous control, when ``control_distance(u_prev, u) >= sigma``, when
    ``r`` is ~0, or when ``|R sin(beta) / r| > 1`` (the push line does not reach radius r).
    """
    if u_prev is None:
        return None
    u = np.asarray(u, dtype=float)
    if not control_distance(u_prev, u) < sigma or r < min_r:
        return None
    alpha, beta = float(u[0]), float(u[1])
    ratio = radius_m * np.sin(beta) / r
    if abs(ratio) > 1.0:
        return None
    gamma = alpha + beta - np.arcsin(ratio)
    return np.array([r * np.cos(gamma), r * np.sin(gamma)])


def rotation(theta: float) -> np.ndarray:
    """2x2 rotation matrix for ``theta`` radians."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def body_to_table_point(pose_xyt, p_body) -> np.ndarray:
    """Map body-frame point(s) ``(..., 2)`` to the table frame given the object pose (m, m, rad)."""
    pose = np.asarray(pose_xyt, dtype=float)
    return np.asarray(p_body, dtype=float) @ rotation(pose[2]).T + pose[:2]


def body_to_table_dir(pose_xyt, d_body) -> np.ndarray:
    """Rotate body-frame direction(s) ``(..., 2)`` into the table frame."""
    return np.asarray(d_body, dtype=float) @ rotation(float(np.asarray(pose_xyt)[2])).T


def table_to_body_point(pose_xyt, p_table) -> np.ndarray:
    """Map table-frame point(s) ``(..., 2)`` into the object's body frame."""
    pose = np.asarray(pose_xyt, dtype=float)
    return (np.asarray(p_table, dtype=float) - pose[:2]) @ rotation(pose[2])
