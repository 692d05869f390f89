"""SE(2) helpers: planar poses as 3x3 homogeneous matrices, batched over leading axes.

Conventions
-----------
* A pose ``xyt = (x, y, theta)`` (metres, metres, radians) maps body-frame points to the table
  frame: ``p_table = R(theta) @ p_body + (x, y)``.
* ``from_xyt`` / ``to_xyt`` convert between ``(..., 3)`` arrays and ``(..., 3, 3)`` matrices.
* A body-frame motion between two poses is ``g = inverse(X_t) @ X_{t+1}`` (``relative``).
* Angles returned by this module are wrapped to ``[-pi, pi)``.
"""

from __future__ import annotations

import numpy as np

#: Weight of the orientation term of the distance Delta, in metres per radian. A rotation of the
#: object by dtheta moves points on its boundary by about ``r * dtheta``; with the object
#: half-sizes of the paper (about 0.05 m) one radian of heading error is "worth" 0.05 m.


def wrap_angle(a):
    """Wrap angles (radians) to ``[-pi, pi)``; works on scalars and arrays."""
    return (np.asarray(a, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def from_xyt(xyt) -> np.ndarray:
    """``(..., 3)`` poses (m, m, rad) -> ``(..., 3, 3)`` homogeneous matrices."""
    xyt = np.asarray(xyt, dtype=float)
    c, s = np.cos(xyt[..., 2]), np.sin(xyt[..., 2])
    T = np.zeros(xyt.shape[:-1] + (3, 3))
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 2] = c, -s, xyt[..., 0]
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2] = s, c, xyt[..., 1]
    T[..., 2, 2] = 1.0
    return T


def to_xyt(T) -> np.ndarray:
    """``(..., 3, 3)`` homogeneous matrices -> ``(..., 3)`` poses with wrapped angle."""
    T = np.asarray(T, dtype=float)
    theta = np.arctan2(T[..., 1, 0], T[..., 0, 0])
    return np.stack([T[..., 0, 2], T[..., 1, 2], wrap_angle(theta)], axis=-1)


def compose(A, B) -> np.ndarray:
    """Matrix product ``A @ B`` of (batched) homogeneous matrices."""
    return np.asarray(A, dtype=float) @ np.asarray(B, dtype=float)


def inverse(T) -> np.ndarray:
    """Closed-form inverse of (batched) rigid transforms (no general matrix inversion)."""
    T = np.asarray(T, dtype=float)
    R = T[..., :2, :2]
    Rt = np.swapaxes(R, -1, -2)
    out = np.zeros_like(T)
    out[..., :2, :2] = Rt
    out[..., :2, 2] = -(Rt @ T[..., :2, 2:3])[..., 0]
    out[..., 2, 2] = 1.0
    return out


def relative(A, B) -> np.ndarray:
    """Motion from A to B expressed in A's frame: ``inverse(A) @ B``."""
    return compose(inverse(A), B)


def compose_xyt(a, b) -> np.ndarray:
    """``to_xyt(from_xyt(a) @ from_xyt(b))`` computed directly on ``(..., 3)`` arrays (fast path)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    return np.stack([x, y, wrap_angle(a[..., 2] + b[..., 2])], axis=-1)


def relative_xyt(a, b) -> np.ndarray:
    """``to_xyt(inverse(from_xyt(a)) @ from_xyt(b))`` on ``(..., 3)`` arrays (fast path)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, wrap_angle(b[..., 2] - a[..., 2])], axis=-1)


def distance(A_xyt, B_xyt, angle_weight: float = 0.0) -> np.ndarray:
    """Delta(A, B) in metres: Euclidean position distance + ``angle_weight * |wrapped dtheta|``.

    Arrays broadcast; ``(..., 2)`` inputs (no angle) give the position distance only.
    """
    A = np.asarray(A_xyt, dtype=float)
    B = np.asarray(B_xyt, dtype=float)
    d = np.hypot(A[..., 0] - B[..., 0], A[..., 1] - B[..., 1])
    if A.shape[-1] >= 3 and B.shape[-1] >= 3 and angle_weight:
        d = d + angle_weight * np.abs(wrap_angle(A[..., 2] - B[..., 2]))
    return d


def nearest_waypoint(pose_xyt, reference, start: int = 0, window: int | None = None,
                     angle_weight: float = 0.0) -> int:
    """Index of the waypoint nearest to ``pose_xyt`` (by ``distance``) in ``[start, start+window)``.

    The search is restricted to a window ahead of ``start`` so progress along the reference is
    monotonic: on a closed reference (a circle ends where it starts) a global search would jump to
    the last waypoint at once. ``reference`` is ``(M, 2)`` (position only) or ``(M, 3)``.
    """
    ref = np.asarray(reference, dtype=float)
    M = len(ref)
    start = int(min(max(start, 0), M - 1))
    stop = M if window is None else int(min(M, start + max(int(window), 1)))
    d = distance(np.asarray(pose_xyt, dtype=float)[: ref.shape[1]], ref[start:stop], angle_weight)
    return start + int(np.argmin(d))
