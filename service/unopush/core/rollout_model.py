"""What the MPC needs from a push model: two capabilities, each an explicit Protocol.

* ``RolloutModel``: batched Gamma (``forward``) and Gamma^-1 (``inverse``); every model has them.
* ``KernelRolloutModel``: the precomputed GP arrays of ``gp.RolloutKernels`` (``PushModels``); with
  them the planner evaluates both models into its own buffers instead of calling ``forward`` and
  ``inverse``.

``rollout_kernels_of`` is the one place deciding which capability the planner uses. A model may also
offer ``typical_step_m`` (m), the scale of the motions it was fitted on (``MPCConfig.clamp_desired``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from unopush.core.gp import RolloutKernels


@runtime_checkable
class RolloutModel(Protocol):
    """Batched Gamma and Gamma^-1."""

    def forward(self, U: np.ndarray) -> np.ndarray:
        """Controls ``U (n, 2)`` (rad) -> body-frame motions ``(n, 3)`` (m, m, rad)."""
        ...

    def inverse(self, G: np.ndarray) -> np.ndarray:
        """Body-frame motions ``G (n, 3)`` (m, m, rad) -> controls ``(n, 2)`` (rad)."""
        ...


@runtime_checkable
class KernelRolloutModel(Protocol):
    """Precomputed ``predict_columns`` arrays of Gamma and Gamma^-1 (see ``gp.RolloutKernels``)."""

    def rollout_kernels(self, precision: str) -> RolloutKernels:
        """The arrays in ``precision`` ("float32" or "float64"); float64 ones if float32 fails its check."""
        ...


def rollout_kernels_of(model, precision: str) -> RolloutKernels | None:
    """``model.rollout_kernels(precision)`` if ``model``'s class is a ``KernelRolloutModel``, else
    None (the planner then calls ``model.forward`` / ``model.inverse``). The check is made on the
    class: the ABC machinery caches it (an ``isinstance`` against a Protocol costs ~10 us a call)."""
    return model.rollout_kernels(precision) if issubclass(type(model), KernelRolloutModel) else None
