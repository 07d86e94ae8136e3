r"""Hybrid fields: which part of a hand stiffness the springs carry and which the motors.

Four joint springs cannot shape every 3x3 hand stiffness: a haptic tunnel (stiff across a path,
nearly free along it) asked of the springs alone forces 105-287 N/m along the path to keep
1000 N/m across it, and the springs that carry the arm's weight cannot go below their envelope
floor (about 2.7 kN/m radially at the neutral posture, for a 1000 N/m target). A target with
``physical_limit`` k_p [N/m] is split by this rule:

1. The springs are asked for :math:`K_p = V \min(\Lambda, k_p) V^T` (:func:`physical_part`):
   K_d with its eigenvalues capped at k_p, the same axes. They achieve K_x (at least as stiff
   as the torque they hold requires: the envelope floor wins over k_p).
2. The motors render the difference actively, every control tick on the measured posture:
   :math:`K_a = K_d - K_x` (:func:`active_part`), symmetric and indefinite:

   - its positive part :math:`K_a^+` (:func:`stiffening_part`) *adds* stiffness where the
     springs are softer than the field (across the tunnel);
   - its negative part :math:`-K_a^-` *softens* where they are stiffer (along the tunnel, and
     radially where the arm's weight keeps the springs stiff). The rendered torque
     :math:`J^T K_a (x_{eq} - x)` goes through the cascade PI's feed-forward, which sets the
     motor-side equilibrium :math:`\theta_{pos,d} = q_{eq} + \tau_{ff} / k`: softening is the
     spring's equilibrium following the hand, so the springs resist only what the field asks.

   The hand then feels :math:`K_x + K_a = K_d`, and the joints
   :math:`K_q + J^T K_a J = K_q^{1/2} (I - P) K_q^{1/2} + J^T K_d J \succeq 0` (P the projector
   on the rows of :math:`J K_q^{-1/2}`): the null-space (swivel) stiffness stays the springs'
   and no direction becomes negative.
3. Each spring is kept at least as stiff as the stiffening it carries,
   :math:`k_i \ge (J^T K_a^+ J)_{ii}` (a floor in the allocator's compliance box, within the
   rate limit), and its envelope keeps the active torque of a 1 cm hand offset free
   (``allocator.ACTIVE_RANGE``). A series-elastic drive passes every motor torque through its
   spring; rendering a virtual spring stiffer than the physical one is not passive (Vallery,
   Ekkelenkamp, van der Kooij & Buss, "Passive and accurate torque control of series elastic
   actuators", IROS 2007): in the simulator a 300 N/m cap with 7 N·m/rad joints and 700 N/m
   active ran away to 155 N·m of rendered torque. A virtual stiffness *below* the physical one
   is the passive side of the same result, so the softening needs no floor. The simulator
   scales :math:`K_a^+` down where a joint's spring is still softer, and then :math:`K_a^-` so
   that :math:`K_x + s K_a^+ - c K_a^-` stays positive semi-definite; both scales are logged
   (:mod:`exo_vsa.sim.impedance`).

Safety reason. The physical part is what protects the patient: it is there when the motors,
the encoders or the controller fail, and it is the compliance an impact meets before any loop
reacts (the active part acts within the torque loop's bandwidth, about 60 s^-1). The springs are
asked for no more than the target in any direction and no more than k_p; they come out stiffer
than k_p only where the torque they hold demands it (the envelope floor: the arm's weight),
which is the stiffness a springs-only allocation of the same load would have, so an impact or
a fault meets nothing stiffer with the hybrid rule than without it. What the active part does:

- stiffening (:math:`K_a^+`) is bounded by the springs themselves (rule 3): lost on a fault,
  the patient is left with the softer springs, never a stiffer one;
- softening (:math:`K_a^-`) never makes the rendered field stiffer than the springs, nor
  negative (rule 2): lost on a fault (motors coasting, commands held), the patient meets the
  physical springs from where the hand is, at most K_x, bounded as above. It is what makes the
  tunnel free along the path; nothing the motors could do wrong in it is stiffer than the
  springs the allocator chose.
"""

from __future__ import annotations

import numpy as np


def _symmetric(matrix: np.ndarray) -> np.ndarray:
    return 0.5 * (matrix + matrix.T)  # type: ignore[no-any-return]


def physical_part(stiffness: np.ndarray, limit: float) -> np.ndarray:
    """K_d with its eigenvalues capped at ``limit`` [N/m] (3, 3) (rule step 1)."""
    eigenvalues, axes = np.linalg.eigh(_symmetric(stiffness))
    return (axes * np.minimum(np.maximum(eigenvalues, 0.0), limit)) @ axes.T  # type: ignore[no-any-return]


def active_part(stiffness: np.ndarray, achieved: np.ndarray) -> np.ndarray:
    """``K_d - K_x`` [N/m] (3, 3), symmetric, stiffening and softening (rule step 2); zeros for
    a non-finite ``achieved``."""
    if not np.isfinite(achieved).all():
        return np.zeros((3, 3))
    return _symmetric(stiffness - achieved)


def stiffening_part(active: np.ndarray) -> np.ndarray:
    """The positive semi-definite part :math:`K_a^+` of an active stiffness [N/m] (3, 3): what
    the motors add to the springs (rule step 3's passivity floor)."""
    eigenvalues, axes = np.linalg.eigh(_symmetric(active))
    return (axes * np.maximum(eigenvalues, 0.0)) @ axes.T  # type: ignore[no-any-return]


def softening_part(active: np.ndarray) -> np.ndarray:
    """:math:`K_a^- = K_a^+ - K_a`, positive semi-definite [N/m] (3, 3): what the motors take
    off the springs (rule step 2)."""
    eigenvalues, axes = np.linalg.eigh(_symmetric(active))
    return (axes * np.maximum(-eigenvalues, 0.0)) @ axes.T  # type: ignore[no-any-return]


def softening_scale(springs: np.ndarray, softening: np.ndarray) -> float:
    """The largest ``c`` in [0, 1] [-] with ``springs - c softening`` positive semi-definite
    (``springs`` [N/m] (3, 3): the springs' hand stiffness plus the stiffening rendered); 0
    (no softening) when ``springs`` is not positive definite."""
    try:
        lower = np.linalg.cholesky(_symmetric(springs))
    except np.linalg.LinAlgError:
        return 0.0
    inverse = np.linalg.inv(lower)
    largest = float(np.linalg.eigvalsh(_symmetric(inverse @ softening @ inverse.T)).max())
    return 1.0 if largest <= 1.0 else 1.0 / largest


__all__ = [
    "active_part",
    "physical_part",
    "softening_part",
    "softening_scale",
    "stiffening_part",
]
