"""Gravity (and velocity-product) torques of the exoskeleton alone, the arm, and both.

The exoskeleton-only torque is the combined model's minus the arm-alone model's
(``ExoModel.arm_model``: the same joints with every exoskeleton link massless), both from
Pinocchio. Each instance owns its ``pin.Data`` so it never disturbs the simulator's.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from exo_vsa.exceptions import ParameterError


class GravityModels:
    """Pinocchio gravity of the combined model, the arm alone and the exoskeleton alone.

    Args:
        exo: The ``ExoModel``; without an arm (``arm_model`` None) the arm terms are zero.
    """

    def __init__(self, exo: Any) -> None:
        self.model = exo.model
        self.data = exo.model.createData()
        self.arm_model = exo.arm_model
        self.arm_data = exo.arm_model.createData() if exo.arm_model is not None else None
        self._zero_a = np.zeros(exo.model.nv)
        self._out = np.zeros(exo.model.nv)

    def combined(self, q: np.ndarray) -> np.ndarray:
        """g(q) of exoskeleton + arm [N·m], (nv,) (a view into Pinocchio's data)."""
        return pin.computeGeneralizedGravity(self.model, self.data, q)

    def arm(self, q: np.ndarray) -> np.ndarray:
        """g(q) of the arm alone [N·m], (nv,) (zeros without an arm)."""
        if self.arm_model is None:
            return self._zero_a
        return pin.computeGeneralizedGravity(self.arm_model, self.arm_data, q)

    def exo_only(self, q: np.ndarray, v: np.ndarray | None = None) -> np.ndarray:
        """Gravity (plus Coriolis/centrifugal when ``v`` is given) of the exoskeleton alone
        [N·m], (nv,): combined minus arm. Returns a preallocated array (overwritten per call)."""
        out = self._out
        if v is None:
            out[:] = self.combined(q)
            out -= self.arm(q)
        else:
            out[:] = pin.rnea(self.model, self.data, q, v, self._zero_a)
            if self.arm_model is not None:
                out -= pin.rnea(self.arm_model, self.arm_data, q, v, self._zero_a)
        return out

    def along(self, q_path: np.ndarray, arm_fraction: float = 0.0) -> np.ndarray:
        """Exoskeleton gravity plus ``arm_fraction`` of the arm's, at each row of ``q_path``
        (N, nq) [rad] -> (N, nv) [N·m]. For precomputing feed-forwards at setup."""
        if not (np.isfinite(arm_fraction) and 0.0 <= arm_fraction <= 1.0):
            raise ParameterError("arm_fraction", arm_fraction, "a value in [0, 1]")
        out = np.empty((q_path.shape[0], self.model.nv))
        for i, q in enumerate(q_path):
            out[i] = self.combined(q)
            out[i] -= (1.0 - arm_fraction) * self.arm(q)
        return out
