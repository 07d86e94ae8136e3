r"""Hybrid fields: which part of a hand stiffness the springs carry and which the motors.

Four joint springs cannot shape every 3x3 hand stiffness: a haptic tunnel (stiff across a path,
nearly free along it) asked of the springs alone forces 105-287 N/m along the path to keep
1000 N/m across it. A target with ``physical_limit`` k_p [N/m] is split by this rule:

1. The springs are asked for :math:`K_p = V \min(\Lambda, k_p) V^T` (:func:`physical_part`):
   K_d with its eigenvalues capped at k_p, the same axes.
2. The motors render the rest actively, every control tick on the measured posture:
   :math:`K_a = \mathrm{PSD}(K_d - K_x)` (:func:`active_part`), K_x the springs' achieved hand
   stiffness, negative eigenvalues dropped.

3. Each spring is kept at least as stiff as the active stiffness it carries,
   :math:`k_i \ge (J^T K_a J)_{ii}` (a floor in the allocator's compliance box, within the
   rate limit), and its envelope keeps the active torque of a 1 cm hand offset free
   (``allocator.ACTIVE_RANGE``). A series-elastic drive passes every motor torque through its
   spring; rendering a virtual spring stiffer than the physical one is not passive (Vallery,
   Ekkelenkamp, van der Kooij & Buss, "Passive and accurate torque control of series elastic
   actuators", IROS 2007): in the simulator a 300 N/m cap with 7 N·m/rad joints and 700 N/m
   active ran away to 155 N·m of rendered torque. The simulator also scales K_a down where a
   joint's spring is still softer (:mod:`exo_vsa.sim.impedance`).

Safety reason. The physical part is what protects the patient: it is there when the motors,
the encoders or the controller fail, and it is the compliance an impact meets before any loop
reacts. So the springs are never asked to be stiffer than the target in any direction, nor
stiffer than k_p (a moderate, stated value), and the active part only ever *adds* stiffness
(a positive semi-definite K_a): no direction is softened actively, so a fault can only leave the
patient with softer (never stiffer) springs than the therapy asked for, and never with a
negative stiffness that the loop was cancelling.
"""

from __future__ import annotations

import numpy as np


def physical_part(stiffness: np.ndarray, limit: float) -> np.ndarray:
    """K_d with its eigenvalues capped at ``limit`` [N/m] (3, 3) (rule step 1)."""
    eigenvalues, axes = np.linalg.eigh(0.5 * (stiffness + stiffness.T))
    return (axes * np.minimum(np.maximum(eigenvalues, 0.0), limit)) @ axes.T  # type: ignore[no-any-return]


def active_part(stiffness: np.ndarray, achieved: np.ndarray) -> np.ndarray:
    """The positive semi-definite part of ``K_d - K_x`` [N/m] (3, 3) (rule step 2); zeros for
    a non-finite ``achieved``."""
    if not np.isfinite(achieved).all():
        return np.zeros((3, 3))
    difference = stiffness - achieved
    eigenvalues, axes = np.linalg.eigh(0.5 * (difference + difference.T))
    return (axes * np.maximum(eigenvalues, 0.0)) @ axes.T  # type: ignore[no-any-return]


__all__ = ["active_part", "physical_part"]
