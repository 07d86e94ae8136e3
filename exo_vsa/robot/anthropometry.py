"""The arm's segments on an anthropometric table: Winter (2009), Table 4.1.

Source: D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley,
2009, Table 4.1 (segment masses, centres of mass and radii of gyration, after Dempster 1955)
and Fig. 4.1 (segment lengths as fractions of stature, after Drillis & Contini 1966):

=========  ===============  =============  ====================  =========================
segment    mass / body mass  length / H     CoM from proximal / L  radius of gyration / L
=========  ===============  =============  ====================  =========================
upper arm  0.028            0.186          0.436                 0.322 (about the CoM)
forearm    0.016            0.146          0.430                 0.303
hand       0.006            0.108          0.506                 0.297
=========  ===============  =============  ====================  =========================

For H = 1.75 m, M = 75 kg: upper arm 2.10 kg, 0.3255 m; forearm 1.20 kg, 0.2555 m; hand
0.45 kg, CoM 0.0956 m past the wrist. Forearm / upper arm = 0.146 / 0.186 = 0.785. Gravity
torque about the elbow with the forearm horizontal: 9.81 (1.20 * 0.430 * 0.2555 + 0.45 *
(0.2555 + 0.506 * 0.189)) = 9.81 * 0.2898 = 2.843 N·m (``tests/test_anthropometry.py``).

What the table does not give, and where it comes from instead:

- The direction of the centre of mass: on the line between the joint centres (the table's
  definition), i.e. along the segment's long axis.
- The inertia tensor's shape: Winter gives one radius of gyration, about a transverse axis
  through the centre of mass. The tensor keeps the principal-moment ratios (the axial moment
  relative to the transverse ones) of example-robot-data's human model (``human.urdf``, links
  ``right_upperarm``, ``right_lowerarm``, ``right_hand``), scaled so that its largest
  transverse moment is ``m (rho L)^2``.
- The kinematic structure (segment frames and joint axes): example-robot-data's human model,
  as before (:mod:`exo_vsa.robot.patient`).

Segment frame (the human model's): y up along the segment (the arm hangs along -y), x
forward, z to the right (right arm); origin at the proximal joint centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Standard gravity used for the figures in this module [m/s^2] (Pinocchio's default too).
GRAVITY = 9.81


@dataclass(frozen=True)
class SegmentRatios:
    """One row of an anthropometric table (dimensionless fractions).

    Attributes:
        mass: Segment mass / body mass [-].
        length: Segment length / stature [-].
        com: Centre of mass distance from the proximal joint / segment length [-].
        gyration: Radius of gyration about the centre of mass (transverse) / segment length [-].
    """

    mass: float
    length: float
    com: float
    gyration: float


#: Winter (2009) Table 4.1 and Fig. 4.1 (module docstring).
WINTER_2009: dict[str, SegmentRatios] = {
    "upper_arm": SegmentRatios(mass=0.028, length=0.186, com=0.436, gyration=0.322),
    "forearm": SegmentRatios(mass=0.016, length=0.146, com=0.430, gyration=0.303),
    "hand": SegmentRatios(mass=0.006, length=0.108, com=0.506, gyration=0.297),
}
#: Citation of :data:`WINTER_2009` (written into reports).
WINTER_2009_SOURCE = (
    "Winter, Biomechanics and Motor Control of Human Movement, 4th ed., 2009, Table 4.1"
)


def segment_mass(ratios: SegmentRatios, body_mass: float) -> float:
    """Segment mass [kg] for a body mass [kg]."""
    return ratios.mass * body_mass


def segment_length(ratios: SegmentRatios, height: float) -> float:
    """Segment length [m] for a stature [m]."""
    return ratios.length * height


def segment_inertia(
    ratios: SegmentRatios, mass: float, length: float, shape: np.ndarray
) -> np.ndarray:
    """Inertia tensor about the centre of mass [kg·m²], (3, 3).

    Args:
        ratios: The table row (its radius of gyration).
        mass: Segment mass [kg].
        length: Segment length [m].
        shape: A reference inertia tensor (3, 3) in the segment frame, whose principal-moment
            ratios are kept (the human model's); its y axis is the segment's long axis.

    Returns:
        ``shape`` scaled so that its largest transverse moment (about x or z) is
        ``mass (gyration length)^2``.
    """
    transverse = max(float(shape[0, 0]), float(shape[2, 2]))
    return np.asarray(shape, dtype=float) * (mass * (ratios.gyration * length) ** 2 / transverse)


def elbow_gravity_torque(height: float, body_mass: float) -> float:
    """Forearm and hand gravity torque about the elbow, forearm horizontal [N·m] (the table's
    figure, independent of any model: the cross-check of the fitted arm)."""
    forearm, hand = WINTER_2009["forearm"], WINTER_2009["hand"]
    l_fa = segment_length(forearm, height)
    moment = segment_mass(forearm, body_mass) * forearm.com * l_fa + segment_mass(
        hand, body_mass
    ) * (l_fa + hand.com * segment_length(hand, height))
    return GRAVITY * moment


__all__ = [
    "GRAVITY",
    "WINTER_2009",
    "WINTER_2009_SOURCE",
    "SegmentRatios",
    "elbow_gravity_torque",
    "segment_inertia",
    "segment_length",
    "segment_mass",
]
