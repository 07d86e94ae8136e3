"""The patient's arm: segments on Winter's table, inertia shapes from example-robot-data's
human model.

Segment masses, lengths, centres of mass and radii of gyration: Winter (2009) Table 4.1
(:mod:`exo_vsa.robot.anthropometry`, the numbers and the citation). What follows describes the
human model, which still gives the kinematic structure and the inertia tensors' shape.

Source of the segments: ``human_description/robots/human.urdf`` of example-robot-data
(Gepetto team, BSD-2), links ``right_upperarm``, ``right_lowerarm`` and ``right_hand`` and the
joint offsets ``right_elbow_Z`` (upper arm length 0.276 m) and ``right_wrist_Z`` (forearm length
0.287 m). The file is read at run time from the installed package, never copied.

Historical scaling law (until issue 14; the segments now come from the table directly;
proportional, geometric similarity, as in the anthropometric tables of Winter,
*Biomechanics and Motor Control of Human Movement*, 4th ed., 2009, ch. 4, where segment
masses are fixed fractions of body mass, segment lengths fixed fractions of stature, and radii
of gyration fixed fractions of segment length):

.. math::  m = m_0 \\frac{M}{M_0}, \\quad l = l_0 \\frac{H}{H_0}, \\quad
           I = I_0 \\frac{M}{M_0} \\left(\\frac{H}{H_0}\\right)^2

with the reference body :math:`M_0` = the model's total mass (74.712 kg, sum of its links) and
:math:`H_0` = its stature, 1.673 m, inferred from the model with Winter's proportions
(glenohumeral height 0.818 H, ankle height 0.039 H; in the model the shoulder is 1.303 m above
the ankle, so H_0 = 1.303 / 0.779).

Frame of the segment data returned here: the human model's (ISB-like): y up along the
segment (the arm hangs along -y), x forward, z to the right; origin at the proximal joint.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from exo_vsa.exceptions import ParameterError, PatientTypeError, URDFError
from exo_vsa.robot.anthropometry import (
    WINTER_2009,
    segment_inertia,
    segment_length,
    segment_mass,
)
from exo_vsa.robot.misalignment import Misalignment
from exo_vsa.robot.urdf_guard import parse_xml

#: Stature of example-robot-data's human model [m] (derived above, module docstring).
REFERENCE_HEIGHT = 1.673
#: Valid patient stature [m] (adults; the scaling law is not meant for children).
HEIGHT_RANGE = (1.20, 2.20)
#: Valid patient body mass [kg].
MASS_RANGE = (35.0, 200.0)

#: The arms a body description can name.
SIDES = ("right", "left")

#: Human-model link and distal joint of each segment (right arm).
_SEGMENT_LINKS = {
    "upper_arm": ("right_upperarm", "right_elbow_Z"),
    "forearm": ("right_lowerarm", "right_wrist_Z"),
    "hand": ("right_hand", None),
}


@dataclass(frozen=True)
class Segment:
    """One arm segment of the patient, in the human model's segment frame.

    Attributes:
        name: ``"upper_arm"``, ``"forearm"`` or ``"hand"``.
        mass: Segment mass [kg].
        com: Centre of mass [m], (3,), from the proximal joint.
        inertia: Inertia tensor about the centre of mass [kg·m²], (3, 3).
        length: Proximal-to-distal joint distance [m] (hand: distance to its centre of mass).
    """

    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    length: float


def human_urdf_path() -> Path:
    """Path of example-robot-data's ``human.urdf`` (installed share folder)."""
    from example_robot_data.robots_loader import getModelPath

    subpath = "human_description/robots/human.urdf"
    return Path(getModelPath(subpath)) / subpath


@functools.lru_cache(maxsize=1)
def reference_segments() -> tuple[float, dict[str, Segment]]:
    """The unscaled right-arm segments and the model's total mass [kg] (read once, cached)."""
    path = human_urdf_path()
    root = parse_xml(path.read_bytes(), path.name)
    total_mass = sum(float(m.get("value")) for m in root.iter("mass"))
    links = {link.get("name"): link for link in root.findall("link")}
    joints = {joint.get("name"): joint for joint in root.findall("joint")}
    segments = {}
    for name, (link_name, distal_joint) in _SEGMENT_LINKS.items():
        inertial = links[link_name].find("inertial")
        if inertial is None:  # pragma: no cover - the shipped model has them
            raise URDFError(f"link '{link_name}'", "human model segment has no inertial")
        mass = float(inertial.find("mass").get("value"))
        com = np.array([float(v) for v in inertial.find("origin").get("xyz").split()])
        node = inertial.find("inertia")
        i = {k: float(node.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        tensor = np.array(
            [
                [i["ixx"], i["ixy"], i["ixz"]],
                [i["ixy"], i["iyy"], i["iyz"]],
                [i["ixz"], i["iyz"], i["izz"]],
            ]
        )
        if distal_joint is not None:
            offset = [float(v) for v in joints[distal_joint].find("origin").get("xyz").split()]
            length = float(np.linalg.norm(offset))
        else:
            length = float(np.linalg.norm(com))
        segments[name] = Segment(name, mass, com, tensor, length)
    return total_mass, segments


@dataclass(frozen=True)
class Anthropometry:
    """The patient's body size and side; the arm segments follow from Winter's table
    (:mod:`exo_vsa.robot.anthropometry`).

    This is what :func:`~exo_vsa.robot.load_exoskeleton` fits the exoskeleton to
    (``anthropometry=``). It is not a behaviour model: what the patient's muscles do is a
    :class:`~exo_vsa.patients.PatientModel` (``simulate(..., patient=...)``).

    Attributes:
        height: Stature H [m], in :data:`HEIGHT_RANGE`. Default 1.75 m: a 50th-percentile
            adult male, rounded (DIN 33402-2 / ISO 7250 tables give 1.73-1.76 m).
        mass: Body mass M [kg], in :data:`MASS_RANGE`. Default 75 kg: a 50th-percentile adult
            male, rounded (same tables: 73-78 kg; NHANES US figures are heavier).
        side: ``"right"`` or ``"left"``: the arm in the exoskeleton. The left model is the
            right one mirrored in the sagittal (x-z) plane, joint axes flipped so that the same
            joint angles give the mirrored posture (:func:`exo_vsa.robot.fit.mirror_urdf`):
            the tasks, references and patient models carry over unchanged.
        misalignment: Offset of the exoskeleton's joint centres from this patient's anatomical
            ones (:class:`~exo_vsa.robot.misalignment.Misalignment`), default none.
    """

    height: float = 1.75
    mass: float = 75.0
    side: str = "right"
    misalignment: Misalignment = Misalignment()

    def __post_init__(self) -> None:
        for field, value, (low, high), unit in (
            ("height", self.height, HEIGHT_RANGE, "m"),
            ("mass", self.mass, MASS_RANGE, "kg"),
        ):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(field, value, f"a number in [{low}, {high}] {unit}")
            if not (math.isfinite(value) and low <= value <= high):
                raise ParameterError(field, value, f"a number in [{low}, {high}] {unit}")
        if self.side not in SIDES:
            raise ParameterError("side", self.side, f"one of {list(SIDES)}")
        if not isinstance(self.misalignment, Misalignment):
            raise ParameterError("misalignment", self.misalignment, "a Misalignment")

    @property
    def length_scale(self) -> float:
        """H / H_0 [-]: lengths scale by it."""
        return self.height / REFERENCE_HEIGHT

    @property
    def mass_scale(self) -> float:
        """M / M_0 [-]: masses scale by it."""
        return self.mass / reference_segments()[0]

    def segment(self, name: str) -> Segment:
        """The segment ``"upper_arm"``, ``"forearm"`` or ``"hand"`` from Winter's table, in the
        human model's segment frame (right arm; the fit mirrors it for the left).

        Mass ``m = r_m M``, length ``L = r_L H``, centre of mass at ``r_c L`` along the segment
        (-y), inertia with the human model's principal ratios and the table's transverse
        radius of gyration (:func:`~exo_vsa.robot.anthropometry.segment_inertia`). The hand's
        ``length`` is the wrist-to-centre-of-mass distance (the grip point).

        Raises:
            ParameterError: Unknown segment name.
        """
        segments = reference_segments()[1]
        if name not in segments:
            raise ParameterError("segment", name, f"one of {sorted(segments)}")
        ratios = WINTER_2009[name]
        mass = segment_mass(ratios, self.mass)
        length = segment_length(ratios, self.height)
        com = np.array([0.0, -ratios.com * length, 0.0])
        inertia = segment_inertia(ratios, mass, length, segments[name].inertia)
        return Segment(name, mass, com, inertia, length if name != "hand" else -float(com[1]))

    @property
    def upper_arm_length(self) -> float:
        """Shoulder (glenohumeral centre) to elbow axis [m]."""
        return self.segment("upper_arm").length

    @property
    def forearm_length(self) -> float:
        """Elbow axis to wrist centre [m]."""
        return self.segment("forearm").length

    @property
    def hand_offset(self) -> float:
        """Wrist centre to the hand's centre of mass (the grip point) [m]."""
        return self.segment("hand").length

    @property
    def arm_mass(self) -> float:
        """Upper arm + forearm + hand [kg]."""
        return sum(self.segment(n).mass for n in _SEGMENT_LINKS)

    # An Anthropometry passed where the simulator expects a PatientModel reaches these two
    # hooks first: refuse it by name rather than with an AttributeError deep in the loop.
    def reset(self, exo: object) -> None:
        """Refuse to act as a behaviour model (raises :class:`PatientTypeError`)."""
        raise PatientTypeError(self)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Refuse to act as a behaviour model (raises :class:`PatientTypeError`)."""
        raise PatientTypeError(self)


@dataclass(frozen=True)
class Patient(Anthropometry):
    """Deprecated name of :class:`Anthropometry` (the body size), kept for old scripts.

    Constructing one warns (``DeprecationWarning``); it is an :class:`Anthropometry` in every
    other respect.
    """

    def __post_init__(self) -> None:
        warnings.warn(
            "exo_vsa.robot.Patient is deprecated: the body size is now Anthropometry "
            "(a behaviour model is an exo_vsa.patients.PatientModel)",
            DeprecationWarning,
            stacklevel=3,
        )
        super().__post_init__()
