"""Cuff forces on the patient and their body-region limits: the cuff-force provider.

**Estimate** (until the arm is its own chain coupled by compliant cuffs, issue 14): the arm is
rigidly attached at the two cuffs, so the force each cuff carries is estimated from the joint
torques the exoskeleton applies to the arm (``log.interaction_torque``, arm-alone inverse
dynamics minus the patient's own torques) over the cuffs' lever arms: the least-norm pair of cuff
wrenches that produces those torques through the cuff frames' Jacobians (Pinocchio frame
placements),

.. math:: \\tau = \\sum_c J_c^T w_c,\\qquad w = \\arg\\min |w|^2 \\;\\text{s.t. that}, \\qquad
   F_c = |w_c|,

with ``w_c = (f_c, m_c / r_c)``: the cuff's force and its moment over the cuff's radius
``r_c`` (:data:`CUFF_RADIUS`, the moment is carried by the shell at the limb's surface), so that a
torque about an axis that passes through a cuff still shows as a force. For one joint and one
cuff this is the joint torque over the cuff's distance from the joint axis. It is an estimate:
the true split between the cuffs depends on their compliance, which this model does not have.

**The hook**: :func:`cuff_forces` is the one function the campaign and the metrics call. To use
issue 14's logged cuff forces, make it return them (cuff name -> (N,) newtons from the log).
The online supervisor uses the same lever arms (:func:`cuff_force_map`) on its measured spring
torques: it has no cuff force sensor.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

#: Cuff frame names, proximal first.
CUFF_FRAMES: tuple[str, ...] = ("upper_arm_cuff", "forearm_cuff")

#: Radius at which a cuff carries a moment as a force [m] (an adult upper arm or forearm: 4-5
#: cm; chosen).
CUFF_RADIUS = 0.05

#: Relative singular-value cutoff of the least-norm map (:func:`cuff_force_map`) [-].
SINGULAR_CUTOFF = 0.05


@dataclass(frozen=True)
class BodyRegionLimit:
    """Force limits of one body region (ISO/TS 15066:2016 Annex A; reference notes section 5).

    Attributes:
        region: Body region.
        quasi_static: Quasi-static contact limit [N] (exceeded: above it for longer than
            ``transient_time``).
        transient: Transient contact limit [N] (exceeded: any sample above it); twice the
            quasi-static one.
        transient_time: Longest transient contact [s] (0.5 s).
    """

    region: str
    quasi_static: float
    transient: float
    transient_time: float = 0.5


#: Cuff -> the body region it presses on.
CUFF_LIMITS: dict[str, BodyRegionLimit] = {
    "upper_arm_cuff": BodyRegionLimit("upper arm", 150.0, 300.0),
    "forearm_cuff": BodyRegionLimit("forearm", 160.0, 320.0),
}


def cuff_frames(exo: Any) -> tuple[str, ...]:
    """The :data:`CUFF_FRAMES` present in ``exo.model`` (none for a model without cuffs)."""
    return tuple(name for name in CUFF_FRAMES if exo.model.existFrame(name))


def cuff_force_map(exo: Any, q: np.ndarray, data: Any = None) -> np.ndarray:
    """The least-norm map from the actuated joints' torques [N·m] to the cuff wrenches
    ``(f_c [N], m_c / r_c [N])`` (module docstring): (6 * cuffs, n) [1/m].

    Args:
        exo: The ``ExoModel``.
        q: Configuration [rad].
        data: A Pinocchio workspace for ``exo.model`` (default: a new one).
    """
    model = exo.model
    data = data if data is not None else model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    v_index = list(exo.v_indices)
    columns = []
    for name in cuff_frames(exo):
        jacobian = pin.getFrameJacobian(
            model, data, model.getFrameId(name), pin.LOCAL_WORLD_ALIGNED
        )[:, v_index]
        jacobian[3:] *= CUFF_RADIUS  # w = (f, m / r): tau = Jv^T f + (r Jw)^T (m / r)
        columns.append(jacobian.T)
    if not columns:
        return np.zeros((0, len(v_index)))
    torque_of_wrench = np.hstack(columns)  # (n, 6 * cuffs)
    # near a gimbal lock of the shoulder (flexion at 90 deg: abduction and rotation axes
    # aligned) a torque difference between aligned joints moves no cuff and is carried by the
    # structure: directions below 5 % of the largest singular value are dropped
    return np.linalg.pinv(torque_of_wrench, rcond=SINGULAR_CUTOFF)


def estimated_cuff_forces(exo: Any, log: Any) -> dict[str, np.ndarray]:
    """The estimate (module docstring): cuff name -> force magnitude per logged sample [N]."""
    names = cuff_frames(exo)
    torques = np.asarray(log.interaction_torque, dtype=float)
    out = {name: np.zeros(len(torques)) for name in names}
    if not names or not np.isfinite(torques).any():
        return out
    data = exo.model.createData()
    for k, config in enumerate(np.asarray(log.q)):
        wrench = cuff_force_map(exo, config, data) @ np.nan_to_num(torques[k])
        for c, name in enumerate(names):
            out[name][k] = float(np.linalg.norm(wrench[6 * c : 6 * c + 6]))
    return out


def cuff_forces(exo: Any, log: Any) -> dict[str, np.ndarray]:
    """Cuff name -> force on the patient per logged sample [N]: **the cuff-force provider**.

    The simulated compliant cuffs' forces (issue 14: the log's ``cuff_force``, upper arm then
    forearm) when the run had them; :func:`estimated_cuff_forces` (joint torque over the
    cuff's lever arm) for a welded arm.
    """
    force = log.arrays.get("cuff_force") if hasattr(log, "arrays") else None
    if force is not None and force.ndim == 3 and np.isfinite(force).any():
        magnitude = np.linalg.norm(np.nan_to_num(force), axis=2)
        return {name: magnitude[:, c] for c, name in enumerate(CUFF_LIMITS)}
    return estimated_cuff_forces(exo, log)


def peaks(forces: dict[str, np.ndarray]) -> dict[str, float]:
    """Cuff name -> peak force [N] (0 for an empty run)."""
    return {name: float(np.max(values)) if len(values) else 0.0 for name, values in forces.items()}


def exceedances(
    forces: dict[str, np.ndarray], dt: float, mask: np.ndarray | None = None
) -> dict[str, dict[str, bool]]:
    """Cuff name -> ``{"quasi_static": above its limit for > transient_time, "transient": any
    sample above the transient limit}`` (:data:`CUFF_LIMITS`), counting only the samples where
    ``mask`` is True (default: all). ``dt`` is the sample period [s]."""
    out = {}
    for name, values in forces.items():
        limit = CUFF_LIMITS[name]
        counted = values if mask is None else np.where(mask, values, 0.0)
        longest = _longest_run(counted > limit.quasi_static) * dt
        out[name] = {
            "quasi_static": bool(longest > limit.transient_time),
            "transient": bool((counted > limit.transient).any()),
        }
    return out


def _longest_run(flags: np.ndarray) -> int:
    """Length of the longest run of True samples."""
    if not flags.any():
        return 0
    padded = np.concatenate(([0], flags.astype(np.int8), [0]))
    edges = np.flatnonzero(np.diff(padded))
    return int(np.max(edges[1::2] - edges[::2]))


__all__ = [
    "CUFF_FRAMES",
    "CUFF_LIMITS",
    "CUFF_RADIUS",
    "BodyRegionLimit",
    "cuff_force_map",
    "cuff_forces",
    "cuff_frames",
    "estimated_cuff_forces",
    "exceedances",
    "peaks",
]
