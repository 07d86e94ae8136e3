"""The load term of the congruence transform, which the allocator leaves out (measured here).

Under a load wrench F held at a frame, the joint stiffness seen at the frame is
``J^T K J + (dJ^T/dq) F``; :class:`~exo_vsa.allocation.ImpedanceAllocator` uses the unloaded map.
:func:`loaded_cartesian_stiffness` computes the loaded one with Pinocchio so the omission can be
measured (``tests/test_allocator.py``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from exo_vsa.robot import ExoModel


def loaded_cartesian_stiffness(
    exo: ExoModel,
    q: np.ndarray,
    stiffness: np.ndarray,
    wrench: np.ndarray,
    frame: str | None = None,
    step: float = 1e-6,
) -> np.ndarray:
    r"""Cartesian stiffness [N/m] including the load term of the congruence transform.

    Joint-space stiffness under a wrench F held at the frame: :math:`K_q = \mathrm{diag}(k) -
    \partial (J^T F)/\partial q` (the geometric term, by central differences of Pinocchio's
    frame Jacobian); its Cartesian image is :math:`(J K_q^{-1} J^T)^{-1}` (linear part).

    Args:
        exo: The ExoModel.
        q: Configuration [rad].
        stiffness: Joint stiffness (n,) [N·m/rad].
        wrench: (6,) wrench at the frame [N, N·m], world-aligned.
        frame: Frame name (default: hand).
        step: Finite-difference step [rad].
    """
    model, data = exo.model, exo.model.createData()
    frame_id = model.getFrameId(frame or exo.hand_frame)
    v_idx = list(exo.v_indices)
    n = len(v_idx)

    def torque(config: np.ndarray) -> np.ndarray:
        jac = pin.computeFrameJacobian(model, data, config, frame_id, pin.LOCAL_WORLD_ALIGNED)
        return np.asarray(jac[:, v_idx].T @ wrench)

    geometric = np.zeros((n, n))
    for k, index in enumerate(v_idx):
        dv = np.zeros(model.nv)
        dv[index] = step
        plus = torque(pin.integrate(model, q, dv))
        minus = torque(pin.integrate(model, q, -dv))
        geometric[:, k] = (plus - minus) / (2.0 * step)
    joint = np.diag(stiffness) - geometric
    jac = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)[:3, v_idx]
    compliance = jac @ np.linalg.solve(joint, jac.T)
    return np.linalg.inv(compliance)
