"""The training set D of (control, body-frame motion) pairs shared by both GP models (Alg. 2, 3)."""

from __future__ import annotations

import numpy as np

from unopush.core.controls import control_distance
from unopush.errors import ModelError

#: Default epsilon of Alg. 3 (radians, in the (alpha, beta) control space).
EPSILON = 0.05


class PushDataset:
    """Pairs ``u = (alpha, beta)`` (rad) and ``g = (x, y, theta)`` = ``to_xyt(X_t^-1 X_{t+1})`` (m, rad).

    ``add`` applies the epsilon rule of Alg. 3 (drop every stored sample whose control is closer
    than ``epsilon`` to the new one, alpha difference wrapped, then append); ``append`` adds
    without it (Alg. 2, initial exploration).
    """

    def __init__(self, epsilon: float = EPSILON):
        self.epsilon = float(epsilon)
        self._u = np.zeros((0, 2))
        self._g = np.zeros((0, 3))
        self._own = np.zeros(0, bool)  # added with ``add`` (the target's own data) vs transferred/explored

    @property
    def controls(self) -> np.ndarray:
        """``(N, 2)`` controls (rad)."""
        return self._u

    @property
    def motions(self) -> np.ndarray:
        """``(N, 3)`` body-frame motions (m, m, rad)."""
        return self._g

    @property
    def own(self) -> np.ndarray:
        """``(N,)`` True for samples added with ``add`` (online update) since the copy/creation."""
        return self._own

    def mark_transferred(self) -> None:
        """Treat every stored sample as transferred (not the target's own)."""
        self._own = np.zeros(len(self._u), bool)

    def __len__(self) -> int:
        return len(self._u)

    @staticmethod
    def _check(u, g) -> tuple[np.ndarray, np.ndarray]:
        u = np.asarray(u, dtype=float).reshape(-1)
        g = np.asarray(g, dtype=float).reshape(-1)
        if u.shape != (2,) or g.shape != (3,) or not (np.all(np.isfinite(u)) and np.all(np.isfinite(g))):
            raise ModelError(f"bad sample: u {u.shape}, g {g.shape} (need finite (2,), (3,))")
        return u, g

    def append(self, u, g) -> None:
        """Append a sample without the epsilon rule."""
        u, g = self._check(u, g)
        self._u = np.vstack([self._u, u])
        self._g = np.vstack([self._g, g])
        self._own = np.append(self._own, False)

    def add(self, u, g, foreign_radius: float | None = None) -> int:
        """Alg. 3: remove samples with ``||u - u_i|| < epsilon``, then append; returns how many went.
        With ``foreign_radius`` the samples not added by ``add`` (transferred/explored) are removed
        within ``max(epsilon, foreign_radius)`` instead (a forgetting rule, docs/algorithm.md)."""
        u, g = self._check(u, g)
        if len(self):
            d = control_distance(self._u, u)
            keep = d >= self.epsilon
            if foreign_radius is not None:
                keep &= self._own | (d >= foreign_radius)
        else:
            keep = np.zeros(0, bool)
        removed = int(len(self) - keep.sum())
        self._u, self._g, self._own = self._u[keep], self._g[keep], self._own[keep]
        self.append(u, g)
        self._own[-1] = True
        return removed

    def copy(self) -> PushDataset:
        out = PushDataset(self.epsilon)
        out._u, out._g, out._own = self._u.copy(), self._g.copy(), self._own.copy()
        return out

    def to_dict(self) -> dict:
        """Plain JSON-able representation."""
        return {"epsilon": self.epsilon, "controls": self._u.tolist(), "motions": self._g.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> PushDataset:
        try:
            out = cls(float(d.get("epsilon", EPSILON)))
            u = np.asarray(d["controls"], dtype=float).reshape(-1, 2)
            g = np.asarray(d["motions"], dtype=float).reshape(-1, 3)
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"bad data set: {exc}") from exc
        if len(u) != len(g):
            raise ModelError(f"data set has {len(u)} controls but {len(g)} motions")
        out._u, out._g, out._own = u, g, np.zeros(len(u), bool)
        return out
