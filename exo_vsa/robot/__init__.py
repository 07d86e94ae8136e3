"""The robot model: the exoskeleton URDF, the patient's arm, and the hardened loader.

Modules: :mod:`~exo_vsa.robot.urdf_guard` (refuse bad URDFs before any parser),
:mod:`~exo_vsa.robot.patient` (:class:`Anthropometry`: the patient's body size and arm
segments; ``Patient`` is its deprecated name),
:mod:`~exo_vsa.robot.anthropometry` (Winter's segment table),
:mod:`~exo_vsa.robot.misalignment` (exoskeleton joint centres off the anatomical ones),
:mod:`~exo_vsa.robot.coupling` (the physical model: exoskeleton and arm as two chains, cuffs),
:mod:`~exo_vsa.robot.fit` (segment lengths and arm attachment, with yourdfpy; the left arm),
:mod:`~exo_vsa.robot.loader` (:func:`load_exoskeleton`) and :mod:`~exo_vsa.robot.model`
(:class:`ExoModel`).

The exoskeleton (``urdf/exo_vsa_arm.urdf``, right arm). World frame: x forward, y left, z up;
origin at the glenohumeral centre, where the three shoulder axes intersect. At q = 0 the arm
hangs along -z with the elbow straight. Joints, in kinematic (= configuration) order:

- ``shoulder_abduction``: axis -x (fixed in the base). Positive abducts: the hand moves
  laterally (-y) and up.
- ``shoulder_flexion``: axis -y after abduction. Positive flexes: the hand moves forward, up.
- ``shoulder_rotation``: axis +z along the humerus. Positive is internal rotation: with the
  elbow at 90 deg the hand moves medially (+y).
- ``elbow_flexion``: axis -y of the upper arm. Positive flexes: the hand comes toward the
  shoulder.

Gimbal singularity: at ``shoulder_flexion = +-90 deg`` the humerus (rotation axis) lies along
x, parallel to the abduction axis, and the shoulder loses one rotational direction (the
Jacobian of the shoulder's angular velocity drops rank). The default posture keeps 30 deg.

Joint limits (human range of motion, AAOS: Greene & Heckman, *The Clinical Measurement of
Joint Motion*, 1994; Norkin & White, *Measurement of Joint Motion*): abduction -30..180 deg
(adduction across the body 30 deg, Kapandji, *The Physiology of the Joints* vol. 1), flexion
-60 (extension) .. 180 deg, rotation -90 (external) .. 70 (internal) deg, elbow 0..150 deg.
Effort 55.7 N·m and velocity 43 rpm = 4.503 rad/s: the DSO-VSA's nominal torque and speed
(paper Table I), written to 1e-6 in the URDF.

Masses: each DSO-VSA 2.01 kg = 1.24 kg without motors (paper Table I) + 0.30 kg for M1, a
maxon EC frameless DT50 M kit (stator + rotor, catalogue class) + 0.47 kg for M2, a maxon
EC 60 flat (catalogue class, Ø60 mm); modelled as a solid cylinder r = 50 mm, h = 70 mm.
Actuators: abduction on the base (back frame), flexion 120 mm lateral of the shoulder,
rotation on the flexion bracket, elbow 100 mm lateral of the elbow axis. Brackets 0.40 kg
each; aluminium bars 0.45 kg (upper arm) and 0.30 kg (forearm), solid rods r = 15 mm, 70 mm
lateral; cuffs 0.25 kg (upper arm, at half length, thin ring r = 55 mm) and 0.20 kg (forearm,
at 0.6 of its length, r = 45 mm): moving exoskeleton mass 8.03 kg (13.04 kg with the base
and abduction actuator, which do not move). Segment lengths follow the patient
(:mod:`exo_vsa.robot.patient`); the shipped URDF has 0.289 m and 0.300 m.
"""

from exo_vsa.robot.loader import EXO_JOINTS, default_urdf_path, load_exoskeleton
from exo_vsa.robot.misalignment import Misalignment
from exo_vsa.robot.model import ExoModel
from exo_vsa.robot.patient import Anthropometry, Patient

__all__ = [
    "EXO_JOINTS",
    "Anthropometry",
    "ExoModel",
    "Misalignment",
    "Patient",
    "default_urdf_path",
    "load_exoskeleton",
]
