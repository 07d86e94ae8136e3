r"""Damping as part of the impedance: the joint damping matrix the motors render.

The physical springs render stiffness; damping has to come from the motors, through the
cascade PI's feed-forward torque ``tau_ff = -D qdot_est`` (reference notes, section 4). This
module resolves an :class:`~exo_vsa.allocation.ImpedanceTarget`'s damping into the joint
damping matrix D [N·m·s/rad] (n, n):

- a matrix target: ``D = J^T D_x J + diag(D_joint)`` (``cartesian_damping``, ``joint_damping``);
- otherwise the damping ratio ``zeta`` on every mode of the rendered joint stiffness K_q and the
  joint-space inertia M (the mass matrix of the actuated joints, the arm included):

  .. math:: D = 2\zeta\, M^{1/2} \left(M^{-1/2} K_q M^{-1/2}\right)^{1/2} M^{1/2},

  so that each undamped mode ``omega_k`` of ``(M, K_q)`` gets ``2 zeta omega_k`` (modal, or
  "stiffness-and-inertia-proportional", damping); for one joint it is ``2 zeta sqrt(k I)``.

Above the torque loop's bandwidth (the deflection loop, about 60 s^-1) rendered damping fades:
a stiff joint's link mode (about 11 Hz at 3000 N·m/rad) is not reached by the motors alone.
:data:`DAMPED_FREQUENCY` caps the modal frequency used for D (so the rendered damping torque
stays inside what the loop can follow); a mode above it gets proportionally less than zeta.

With compliant cuffs (issue 14) the motors' damping torque acts on the exoskeleton's links,
which hold the arm only through the cuffs' springs (about 3 kN/m): above the cuff modes the
damped joint carries the exoskeleton link alone (the elbow's 0.012 kg·m^2 instead of the
welded 0.089). Resolved against the welded inertia, the elbow's 4.7 N·m·s/rad damped that link
at 400 s^-1, far past the torque loop and the 40 Hz velocity filter, and with their lag it
pumped the exoskeleton-on-cuff mode into a 30 Hz limit cycle (1.2 rad/s on a 300 N·m/rad
hold). :func:`cap_damping` applies the same ceiling to that mode: no joint's damping rate on
its own link ``D_ii / I_link,ii`` exceeds :data:`DAMPED_FREQUENCY`.
"""

from __future__ import annotations

import numpy as np

from exo_vsa.allocation.target import ImpedanceTarget

#: Highest modal frequency the ratio is resolved at [rad/s]: the deflection loop's gain (about
#: 60 s^-1) is where rendered damping starts to fade; modes above are damped as if at it.
DAMPED_FREQUENCY = 60.0


def _sqrt_spd(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(M^1/2, M^-1/2)`` of a symmetric positive definite matrix."""
    eigenvalues, vectors = np.linalg.eigh(0.5 * (matrix + matrix.T))
    eigenvalues = np.maximum(eigenvalues, 1e-12 * max(float(eigenvalues.max()), 1e-300))
    root = np.sqrt(eigenvalues)
    return (vectors * root) @ vectors.T, (vectors / root) @ vectors.T


def modal_damping(
    stiffness: np.ndarray, mass: np.ndarray, ratio: float, ceiling: float = DAMPED_FREQUENCY
) -> np.ndarray:
    """``2 zeta M^1/2 (M^-1/2 K M^-1/2)^1/2 M^1/2`` [N·m·s/rad] (n, n) with every modal
    frequency capped at ``ceiling`` [rad/s] (module docstring).

    Args:
        stiffness: Rendered joint stiffness K_q [N·m/rad] (n, n), symmetric PSD.
        mass: Joint-space inertia M [kg·m^2] (n, n), symmetric positive definite.
        ratio: Damping ratio zeta [-].
        ceiling: Highest modal frequency resolved [rad/s].
    """
    root, inverse_root = _sqrt_spd(mass)
    normalised = inverse_root @ stiffness @ inverse_root
    eigenvalues, vectors = np.linalg.eigh(0.5 * (normalised + normalised.T))
    frequencies = np.minimum(np.sqrt(np.maximum(eigenvalues, 0.0)), ceiling)
    return 2.0 * ratio * root @ ((vectors * frequencies) @ vectors.T) @ root


def cap_damping(
    damping: np.ndarray, link_inertia: np.ndarray, ceiling: float = DAMPED_FREQUENCY
) -> np.ndarray:
    """``D`` [N·m·s/rad] (n, n) scaled so that ``D_ii <= ceiling * I_ii`` on every joint
    (module docstring: the cuffs' rule): ``S D S`` with ``S_ii = min(1, sqrt(ceiling I_ii /
    D_ii))``, which keeps D symmetric positive semi-definite and caps its diagonal exactly.

    Args:
        damping: Joint damping matrix D [N·m·s/rad] (n, n).
        link_inertia: Joint-space inertia of the links the motors drive [kg·m^2] (n, n)
            (the exoskeleton's own, without the arm strapped to it).
        ceiling: Highest damping rate on a link [s^-1].
    """
    diagonal = np.diag(damping)
    limit = ceiling * np.diag(link_inertia)
    scale = np.sqrt(np.minimum(1.0, limit / np.maximum(diagonal, 1e-300)))
    return scale[:, None] * damping * scale[None, :]  # type: ignore[no-any-return]


def joint_damping(
    target: ImpedanceTarget,
    stiffness: np.ndarray,
    mass: np.ndarray,
    jacobian: np.ndarray,
) -> np.ndarray:
    """The joint damping matrix D [N·m·s/rad] (n, n) of ``target`` (module docstring).

    Args:
        target: The impedance target (damping matrices or ratio).
        stiffness: Rendered joint stiffness K_q [N·m/rad] (n, n) (the springs' diagonal plus
            any active part ``J^T K_a J``).
        mass: Joint-space inertia of the actuated joints [kg·m^2] (n, n).
        jacobian: Translational hand Jacobian (3, n) [m/rad].
    """
    if target.damped_by_matrix:
        n = stiffness.shape[0]
        damping = np.zeros((n, n))
        if target.cartesian_damping is not None:
            damping += jacobian.T @ target.cartesian_damping @ jacobian
        if target.joint_damping is not None:
            damping += np.diag(target.joint_damping)
        return damping
    if target.damping_ratio == 0.0:
        return np.zeros_like(stiffness)
    return modal_damping(stiffness, mass, target.damping_ratio)


__all__ = ["DAMPED_FREQUENCY", "cap_damping", "joint_damping", "modal_damping"]
