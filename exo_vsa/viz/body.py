"""The patient's body around the exoskeleton, as a few primitives (pure geometry, no meshcat).

The exoskeleton's URDF carries the right arm only (shoulder at the origin, x forward, y medial
towards the body, z up). To read the arm as an arm, :func:`body_shapes` returns a torso, neck,
head, the other (left) shoulder and arm, two legs and the floor under the feet, sized from the
patient's stature H with Winter's segment proportions (Winter, *Biomechanics and Motor Control
of Human Movement*, 4th ed., 2009, Fig. 4.1, after Drillis & Contini): shoulder height 0.818 H,
chin 0.870 H, hip 0.530 H, shoulder width 0.259 H, hip width 0.191 H, upper arm 0.186 H, forearm
0.146 H. The stature comes from the model itself (:func:`stature_from_upper_arm`): the
exoskeleton is fitted to the patient's upper arm, which is a fixed fraction of the stature in
:mod:`exo_vsa.robot.patient`'s scaling law.

Only the shapes are drawn, never simulated: the body is context for the eye.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exo_vsa.exceptions import ParameterError

#: Winter's proportions (fractions of stature H), module docstring.
SHOULDER_HEIGHT, CHIN_HEIGHT, HIP_HEIGHT = 0.818, 0.870, 0.530
SHOULDER_WIDTH, HIP_WIDTH = 0.259, 0.191
UPPER_ARM, FOREARM = 0.186, 0.146
#: Chest depth as a fraction of stature (about 0.22 m for a 1.75 m adult; not in Winter's
#: figure, from ISO 7250 chest-depth tables' 50th percentile).
CHEST_DEPTH = 0.125
#: Colours: clothes (torso, legs), skin (head, other arm), floor.
CLOTHES, SKIN, FLOOR = (0.45, 0.52, 0.62), (0.93, 0.78, 0.66), (0.80, 0.80, 0.78)


@dataclass(frozen=True)
class Shape:
    """One primitive of the body.

    Attributes:
        name: Node name (``torso``, ``head``, ...).
        kind: ``"box"`` (size = side lengths), ``"sphere"`` (size[0] = radius) or
            ``"cylinder"`` (size = (radius, length), axis along world z).
        size: Dimensions [m] as ``kind`` says.
        centre: Centre [m], world frame (the shoulder joint at the origin).
        rgb: Colour in [0, 1].
        opacity: In (0, 1].
    """

    name: str
    kind: str
    size: tuple[float, ...]
    centre: tuple[float, float, float]
    rgb: tuple[float, float, float]
    opacity: float = 1.0


def stature_from_upper_arm(upper_arm_length: float) -> float:
    """Return the stature H [m] whose fitted arm has this upper arm [m] (shoulder to elbow
    axis): the fit scales it to Winter's 0.186 H
    (:data:`exo_vsa.robot.anthropometry.WINTER_2009`)."""
    from exo_vsa.robot.anthropometry import WINTER_2009

    if not upper_arm_length > 0:
        raise ParameterError("upper_arm_length", upper_arm_length, "> 0 [m]")
    return float(upper_arm_length / WINTER_2009["upper_arm"].length)


def floor_height(stature: float) -> float:
    """Return the floor's z [m] below a shoulder at z = 0 (feet on it): ``-0.818 H``."""
    return -SHOULDER_HEIGHT * stature


def body_shapes(stature: float) -> list[Shape]:
    """Return the primitives of a standing body whose right shoulder joint is the origin.

    Args:
        stature: Patient height H [m], > 0.
    """
    if not stature > 0:
        raise ParameterError("stature", stature, "> 0 [m]")
    h = stature
    mid = 0.5 * SHOULDER_WIDTH * h  # body midline, medial of the right shoulder (+y)
    torso_height = (SHOULDER_HEIGHT - HIP_HEIGHT) * h
    neck = (CHIN_HEIGHT - SHOULDER_HEIGHT) * h
    head_radius = 0.5 * (1.0 - CHIN_HEIGHT) * h
    arm_radius, leg_radius = 0.025 * h, 0.04 * h
    arm_length = (UPPER_ARM + FOREARM) * h
    leg_length = HIP_HEIGHT * h
    floor_z = floor_height(h)
    return [
        Shape(
            "torso",
            "box",
            (CHEST_DEPTH * h, HIP_WIDTH * h, torso_height),
            (0.0, mid, -0.5 * torso_height),
            CLOTHES,
        ),
        Shape("neck", "cylinder", (0.03 * h, neck), (0.0, mid, 0.5 * neck), SKIN),
        Shape("head", "sphere", (head_radius,), (0.0, mid, neck + head_radius), SKIN),
        Shape("left_shoulder", "sphere", (0.03 * h,), (0.0, 2 * mid, 0.0), CLOTHES),
        Shape(
            "left_arm",
            "cylinder",
            (arm_radius, arm_length),
            (0.0, 2 * mid + 0.01 * h, -0.5 * arm_length),
            SKIN,
        ),
        *(
            Shape(
                f"{side}_leg",
                "cylinder",
                (leg_radius, leg_length),
                (0.0, mid + offset * h, floor_z + 0.5 * leg_length),
                CLOTHES,
            )
            for side, offset in (("right", -0.05), ("left", 0.05))
        ),
        Shape("floor", "box", (2.0, 2.0, 0.01), (0.0, mid, floor_z - 0.005), FLOOR),
    ]


def framing_points(stature: float) -> np.ndarray:
    """Points [m] the camera keeps in view with the arm: the head's top, the torso's corners
    (not the legs and floor: the arm would shrink to a corner of the view)."""
    points = []
    for shape in body_shapes(stature):
        if shape.name not in ("torso", "head"):
            continue
        centre = np.array(shape.centre)
        half = np.array(shape.size if shape.kind == "box" else (shape.size[0],) * 3) / 2
        if shape.kind == "sphere":
            half = half * 2
        for sign in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T:
            points.append(centre + sign * half)
    return np.array(points)
