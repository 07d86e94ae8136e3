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
its own link ``D_ii / I_link,ii`` exceeds :data:`DAMPED_FREQUENCY` (measured: at 120 s^-1 the
300 N·m/rad hold already hunts at 0.01 rad/s on the elbow, at 240 s^-1 at 0.04 rad/s).

The cuffs' transmission (issue 12). The arm is strapped to the links by the cuffs' joint-space
stiffness K_c (``sum J^T K J``, exoskeleton-side Jacobians; at the neutral posture its diagonal
is 190 / 472 / 75 / 72 N·m/rad for abduction / flexion / rotation / elbow). A joint rendering
K_q and D on its link passes the arm, through K_c, the complex stiffness
``K_c (K_q + j omega D) / (K_c + K_q + j omega D)`` (the link's own inertia neglected below the
exoskeleton-on-cuff mode), so the arm's mode at ``omega = sqrt(K_s / M)``, ``K_s`` the series
stiffness, receives only

.. math:: D_{arm} = \frac{K_c^2 D}{(K_c + K_q)^2 + \omega^2 D^2}
    \;\le\; \frac{K_c^2}{2 \omega (K_c + K_q)} \quad (\text{at } \omega D = K_c + K_q).

:func:`through_cuffs` raises each joint's D so that the arm receives what the ratio asks, or
as much as the cuff passes, on the joints whose cuffs are at least as stiff as their spring
(``K_c >= K_q``); on a joint stiffer than its cuffs the gain is small (the bound above) and the
raise only feeds the encoders' quantisation into the link (a 300 N·m/rad hold hunted at
2.3-3 N·m on the abduction joint with it). :func:`cap_damping` then applies.

What no damping at the links can reach. The bound is one of passivity: any impedance the
joint renders on its own link (spring and damper, collocated) adds at most that D_arm to the
arm's mode. For the elbow (K_c 72 N·m/rad, the forearm's 0.089 kg·m^2) it is a damping ratio
of 0.06 at K_q = 300 N·m/rad and 0.02 at 1000, on top of the cuffs' padding (``C = K
damping_time``, ``zeta = omega damping_time / 2``: about 0.1-0.15 at the 3-5 Hz arm modes). So
with the default cuffs a hold at 1000 N·m/rad rings on the cuffs with zeta about 0.15 whatever
the motors do, and a torque-source elbow spasm's cuff torque overshoots by about 1.4x at any
elbow stiffness (21.2 N·m at 120 N·m/rad with or without rendered damping; 19.0 N·m with three
times the padding's damping). Damping the arm harder needs the arm's rate (the arm's motion
estimated from the cuffs' load cells was tried: fed back with a share of 0.6 it gave zeta 0.26
at 1000 N·m/rad but kept the hold hunting at 0.04 rad/s, at a share of 1 it oscillated at
6 Hz: the exoskeleton's torque reaches the arm through K_c (K_q + K_c)^-1, which is not
symmetric, so non-collocated damping is not passive). ``tests/test_impedance.py`` checks the
bound on a lumped elbow (Pinocchio's two-chain inertias, the cuffs' joint stiffness) over every
joint damping from 0 to 1000 N·m·s/rad with no bandwidth cap: a damping ratio of 0.165 at best
at 1000 N·m/rad (the padding alone 0.137), and the 120 N·m/rad spasm's cuff torque at 1.50x of
the spasm at best (1.69x at :data:`DAMPED_FREQUENCY`'s cap).
"""

from __future__ import annotations

import numpy as np

from exo_vsa._numba import njit
from exo_vsa.allocation.target import ImpedanceTarget

#: Highest modal frequency the ratio is resolved at [rad/s]: the deflection loop's gain (about
#: 60 s^-1) is where rendered damping starts to fade; modes above are damped as if at it.
DAMPED_FREQUENCY = 60.0


@njit(cache=True)
def _sqrt_spd(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(M^1/2, M^-1/2)`` of a symmetric positive definite matrix."""
    eigenvalues, vectors = np.linalg.eigh(0.5 * (matrix + matrix.T))
    eigenvalues = np.maximum(eigenvalues, 1e-12 * max(eigenvalues.max(), 1e-300))
    root = np.sqrt(eigenvalues)
    return (vectors * root) @ vectors.T, (vectors / root) @ vectors.T


@njit(cache=True)
def _modal_damping(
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


@njit(cache=True)
def _cap_damping(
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


@njit(cache=True)
def _through_cuffs(
    damping: np.ndarray, stiffness: np.ndarray, cuff_stiffness: np.ndarray, mass: np.ndarray
) -> np.ndarray:
    """``D`` [N·m·s/rad] (n, n) raised so that the arm, behind the cuffs, receives the damping
    D was resolved for (module docstring: the cuffs' transmission): ``S D S`` with
    ``S_ii = sqrt(D_ii' / D_ii)`` and ``D_ii'`` the smaller root of
    ``t(D') D' = D_ii``, ``t(D') = K_c^2 / ((K_c + K_q)^2 + omega^2 D'^2)``, per joint, with
    the arm's mode ``omega = sqrt(K_s / M_ii)`` on the series stiffness ``K_s = K_q K_c /
    (K_q + K_c)``; where no root exists (the cuff cannot pass ``D_ii`` at any D') the most it
    passes, ``D' = (K_c + K_q) / omega``; only on joints with ``K_c,ii >= K_q,ii`` (the others
    keep D), and never below D. :func:`cap_damping` then applies as before.

    Args:
        damping: Joint damping matrix D [N·m·s/rad] (n, n) (resolved against the welded arm).
        stiffness: Rendered joint stiffness K_q [N·m/rad] (n, n).
        cuff_stiffness: The cuffs' joint-space stiffness K_c [N·m/rad] (n, n)
            (``sum J_e^T K J_e`` over the cuffs, exoskeleton-side Jacobians).
        mass: Joint-space inertia of exoskeleton and arm [kg·m^2] (n, n).
    """
    wanted = np.diag(damping)
    k_q, k_c = np.maximum(np.diag(stiffness), 1e-9), np.maximum(np.diag(cuff_stiffness), 1e-9)
    omega = np.sqrt(k_q * k_c / (k_q + k_c) / np.diag(mass))
    total = k_c + k_q
    discriminant = k_c**4 - 4.0 * (wanted * omega * total) ** 2
    raised = np.where(
        discriminant > 0.0,
        (k_c**2 - np.sqrt(np.maximum(discriminant, 0.0)))
        / np.maximum(2.0 * wanted * omega**2, 1e-300),
        total / omega,
    )
    raised = np.where((wanted > 0.0) & (k_c >= k_q), raised, wanted)
    scale = np.sqrt(np.maximum(raised, wanted) / np.maximum(wanted, 1e-300))
    scale = np.where(wanted > 0.0, scale, 1.0)
    return scale[:, None] * damping * scale[None, :]  # type: ignore[no-any-return]


def _floats(array: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(array, dtype=float)


def modal_damping(
    stiffness: np.ndarray, mass: np.ndarray, ratio: float, ceiling: float = DAMPED_FREQUENCY
) -> np.ndarray:
    """:func:`_modal_damping` (compiled) of float copies of the inputs: ``2 zeta M^1/2
    (M^-1/2 K M^-1/2)^1/2 M^1/2`` [N·m·s/rad] with every modal frequency capped at
    ``ceiling`` [rad/s]."""
    return _modal_damping(_floats(stiffness), _floats(mass), float(ratio), float(ceiling))  # type: ignore[no-any-return]


def cap_damping(
    damping: np.ndarray, link_inertia: np.ndarray, ceiling: float = DAMPED_FREQUENCY
) -> np.ndarray:
    """:func:`_cap_damping` (compiled) of float copies: ``S D S`` with ``D_ii <= ceiling
    I_ii`` [N·m·s/rad]."""
    return _cap_damping(_floats(damping), _floats(link_inertia), float(ceiling))  # type: ignore[no-any-return]


def through_cuffs(
    damping: np.ndarray, stiffness: np.ndarray, cuff_stiffness: np.ndarray, mass: np.ndarray
) -> np.ndarray:
    """:func:`_through_cuffs` (compiled) of float copies: D raised so that the arm behind the
    cuffs receives it [N·m·s/rad]."""
    return _through_cuffs(
        _floats(damping), _floats(stiffness), _floats(cuff_stiffness), _floats(mass)
    )  # type: ignore[no-any-return]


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


__all__ = ["DAMPED_FREQUENCY", "cap_damping", "joint_damping", "modal_damping", "through_cuffs"]
