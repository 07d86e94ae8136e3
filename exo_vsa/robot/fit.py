"""Fit the exoskeleton to a patient by editing its URDF with yourdfpy, and attach the arm.

The exoskeleton URDF names the parts the fit moves (contract with ``urdf/exo_vsa_arm.urdf``):
the joints ``elbow_flexion`` and ``elbow_actuator_joint`` sit at the upper arm length below the
shoulder, ``upper_arm_cuff_joint`` at half of it, ``forearm_cuff_joint`` at
:data:`FOREARM_CUFF_FRACTION` of the forearm, ``hand_joint`` (the grip point) at the forearm
length plus the hand offset; the bars ``upper_arm_link`` and ``forearm_link`` keep their mass
and radius and take the new length (solid rod inertia). The arm is attached rigidly: links
``patient_upper_arm`` (to ``upper_arm_link``, origin at the shoulder centre), ``patient_forearm``
and ``patient_hand`` (to ``forearm_link``, at the elbow and at the wrist; the wrist is locked),
each rotated by ``rpy = (pi/2, 0, 0)`` so the human model's frame (y up, x forward, z right)
lines up with the exoskeleton's (z up, x forward, y left): the human shoulder and elbow axes
coincide with the exoskeleton's.
"""

from __future__ import annotations

import copy
import io
import math
from typing import TYPE_CHECKING

import numpy as np
from lxml import etree

from exo_vsa._signals import import_whole
from exo_vsa.exceptions import URDFError
from exo_vsa.robot.patient import Anthropometry, Segment
from exo_vsa.robot.urdf_guard import parse_xml

if TYPE_CHECKING:
    import yourdfpy

#: Links whose presence marks a URDF as an exoskeleton a patient can be strapped into.
CUFF_LINKS = ("upper_arm_cuff", "forearm_cuff")
#: Position of the forearm cuff along the forearm, from the elbow [-].
FOREARM_CUFF_FRACTION = 0.6
#: Prefix of the links that belong to the patient (the arm-alone model keeps only these).
PATIENT_PREFIX = "patient_"
#: Rotation from the human model's segment frame to the exoskeleton's link frame [rad].
HUMAN_TO_EXO_RPY = (math.pi / 2, 0.0, 0.0)

#: Colour of the patient's links (RGBA).
SKIN_RGBA = (0.9, 0.75, 0.65, 1.0)

# yourdfpy pulls in trimesh (about 1.5 s to import): it is imported only when a fit runs.


def _skin() -> yourdfpy.Material:
    import yourdfpy

    return yourdfpy.Material(name="skin", color=yourdfpy.Color(rgba=np.array(SKIN_RGBA)))


def load_urdf_xml(xml: str) -> yourdfpy.URDF:
    """Build a yourdfpy model from URDF text that already passed the guard (no meshes loaded)."""
    # The first import of yourdfpy, whole: trimesh's import guards would swallow a Ctrl-C.
    urdf_module = import_whole("yourdfpy")
    return urdf_module.URDF.load(
        io.BytesIO(xml.encode("utf-8")),
        build_scene_graph=False,
        build_collision_scene_graph=False,
        load_meshes=False,
        load_collision_meshes=False,
    )


def _to_string(urdf: yourdfpy.URDF, source_xml: str) -> str:
    """Serialise, carrying over the source's ``<transmission>`` elements.

    yourdfpy (0.0.60) does not write transmissions back, and its ``write_xml_string`` drops
    its keyword arguments, so the tree is serialised here.
    """
    root = urdf.write_xml().getroot()
    for transmission in parse_xml(source_xml).findall("transmission"):
        root.append(copy.deepcopy(transmission))
    etree.indent(root, space="  ")
    text: bytes = etree.tostring(root, xml_declaration=True, encoding="utf-8")
    return text.decode("utf-8") + "\n"


def _rpy(rpy: tuple[float, float, float], xyz: tuple[float, float, float]) -> np.ndarray:
    roll, pitch, yaw = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    transform = np.eye(4)
    transform[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    transform[:3, 3] = xyz
    return transform


def _joint(urdf: yourdfpy.URDF, name: str) -> yourdfpy.Joint:
    if name not in urdf.joint_map:
        raise URDFError(f"joint '{name}'", "missing: needed to fit the exoskeleton to a patient")
    return urdf.joint_map[name]


def _link(urdf: yourdfpy.URDF, name: str) -> yourdfpy.Link:
    if name not in urdf.link_map or urdf.link_map[name].inertial is None:
        raise URDFError(f"link '{name}'", "missing or massless: needed to fit the exoskeleton")
    return urdf.link_map[name]


def _set_z(joint: yourdfpy.Joint, z: float) -> None:
    origin = np.eye(4) if joint.origin is None else np.array(joint.origin, dtype=float)
    origin[2, 3] = z
    joint.origin = origin


def _resize_bar(link: yourdfpy.Link, length: float) -> None:
    """Give a bar along -z a new length: same mass and radius, solid-rod inertia.

    Raises:
        URDFError: The bar's mass is not finite and > 0, or its inertia is not finite and
            positive definite (the radius is read from its axial moment, so either would give NaN).
    """
    element = f"link '{link.name}'"
    inertial = link.inertial
    mass = float(inertial.mass)
    inertia = np.array(inertial.inertia, dtype=float)
    if not (math.isfinite(mass) and mass > 0.0):
        raise URDFError(
            element, f"mass = {mass!r} kg must be finite and > 0: the fit resizes this bar"
        )
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise URDFError(element, f"inertia = {inertia.tolist()} kg·m² must be finite")
    moments = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    if moments[0] <= 0.0:
        raise URDFError(
            element,
            f"inertia must be positive definite to resize the bar (principal moments "
            f"{moments.tolist()} kg·m²)",
        )
    radius_sq = 2.0 * inertia[2, 2] / mass  # I_axial = m r^2 / 2
    transverse = mass * (3.0 * radius_sq + length**2) / 12.0
    inertial.inertia = np.diag([transverse, transverse, inertia[2, 2]])
    origin = np.eye(4) if inertial.origin is None else np.array(inertial.origin, dtype=float)
    origin[2, 3] = -length / 2.0
    inertial.origin = origin
    for visual in link.visuals:
        cylinder = visual.geometry.cylinder if visual.geometry is not None else None
        if cylinder is not None:
            cylinder.length = length
            v_origin = np.eye(4) if visual.origin is None else np.array(visual.origin)
            v_origin[2, 3] = -length / 2.0
            visual.origin = v_origin


#: URDF attributes that hold numbers (a fitted URDF must hold finite ones only).
NUMERIC_ATTRIBUTES = frozenset(
    {"xyz", "rpy", "value", "ixx", "ixy", "ixz", "iyy", "iyz", "izz", "size", "radius", "length"}
    | {"scale", "lower", "upper", "effort", "velocity", "damping", "friction"}
)


def _where(node: etree._Element) -> str:
    """``link 'name' <tag>``: the element and the link or joint that holds it."""
    for owner in (node, *node.iterancestors()):
        if owner.tag in ("link", "joint") and owner.get("name"):
            inner = "" if owner is node else f" <{node.tag}>"
            return f"{owner.tag} '{owner.get('name')}'{inner}"
    return f"<{node.tag}>"


def check_finite(xml: str, source: str = "fitted urdf") -> str:
    """Return ``xml`` if every numeric attribute holds finite numbers, else raise.

    The last check before a fitted URDF is used or written: ``nan`` never reaches a file (urdfdom
    reports it on stderr and Pinocchio loads the model anyway).

    Raises:
        URDFError: Naming the element, the attribute and its value.
    """
    for node in parse_xml(xml, source).iter():
        for attribute, raw in node.attrib.items():
            if attribute not in NUMERIC_ATTRIBUTES:
                continue
            try:
                finite = all(math.isfinite(float(part)) for part in raw.split())
            except ValueError:
                finite = False
            if not finite:
                raise URDFError(_where(node), f"{attribute} = {raw!r} is not finite")
    return xml


def has_cuffs(link_names: tuple[str, ...] | list[str]) -> bool:
    """Whether a URDF with these links has the cuffs a patient's arm attaches to."""
    return all(name in link_names for name in CUFF_LINKS)


def _patient_link(segment: Segment, radius: float) -> yourdfpy.Link:
    import yourdfpy

    origin = np.eye(4)
    origin[:3, 3] = segment.com
    inertial = yourdfpy.Inertial(origin=origin, mass=segment.mass, inertia=segment.inertia.copy())
    # A cylinder along the segment (-y in the human frame): rotate URDF's z-cylinder onto y.
    visual = yourdfpy.Visual(
        name=f"{PATIENT_PREFIX}{segment.name}_visual",
        origin=_rpy((math.pi / 2, 0.0, 0.0), (0.0, -segment.length / 2, 0.0)),
        geometry=yourdfpy.Geometry(
            cylinder=yourdfpy.Cylinder(radius=radius, length=segment.length)
        ),
        material=_skin(),
    )
    return yourdfpy.Link(
        name=f"{PATIENT_PREFIX}{segment.name}", inertial=inertial, visuals=[visual]
    )


def _numbers(node: etree._Element, attribute: str) -> list[float] | None:
    raw = node.get(attribute)
    return None if raw is None else [float(v) for v in raw.split()]


def _write(node: etree._Element, attribute: str, values: list[float]) -> None:
    node.set(attribute, " ".join(repr(float(v)) for v in values))


def mirror_urdf(xml: str) -> str:
    """The same robot mirrored in the sagittal (x-z) plane: the right arm made a left one.

    A reflection ``M = diag(1, -1, 1)`` maps a frame (R, t) to (M R M, M t): every origin's
    ``xyz`` becomes (x, -y, z) and its ``rpy`` (-roll, pitch, -yaw); inertia tensors become
    ``M I M`` (``ixy``, ``iyz`` change sign). A joint rotation ``R(a, theta)`` becomes
    ``M R(a, theta) M = R(-M a, theta)``: the axis (ax, ay, az) becomes (-ax, ay, -az), so the same
    joint angle gives the mirrored posture and the joint limits carry over unchanged. Visuals
    are primitives symmetric in y (cylinders along z, boxes), so they need no change.

    Raises:
        URDFError: The result holds a non-finite number (:func:`check_finite`).
    """
    root = parse_xml(xml, "mirrored urdf")
    for node in root.iter("origin"):
        xyz, rpy = _numbers(node, "xyz"), _numbers(node, "rpy")
        if xyz is not None:
            _write(node, "xyz", [xyz[0], -xyz[1], xyz[2]])
        if rpy is not None:
            _write(node, "rpy", [-rpy[0], rpy[1], -rpy[2]])
    for node in root.iter("axis"):
        axis = _numbers(node, "xyz")
        if axis is not None:
            _write(node, "xyz", [-axis[0], axis[1], -axis[2]])
    for node in root.iter("inertia"):
        for attribute in ("ixy", "iyz"):
            if node.get(attribute) is not None:
                node.set(attribute, repr(-float(node.get(attribute))))
    etree.indent(root, space="  ")
    text: bytes = etree.tostring(root, xml_declaration=True, encoding="utf-8")
    return check_finite(text.decode("utf-8") + "\n")


def fit_urdf(xml: str, patient: Anthropometry, attach_arm: bool = True) -> str:
    """Return the exoskeleton URDF fitted to ``patient`` (and with the arm attached).

    Args:
        xml: The exoskeleton URDF text (already checked by the guard).
        patient: The patient whose upper arm and forearm lengths the exoskeleton takes (and
            whose ``side`` it is built for: a left arm is the right model mirrored,
            :func:`mirror_urdf`).
        attach_arm: Add the patient's upper arm, forearm and hand as rigid links.

    Returns:
        One standalone URDF (primitive visuals only) that any URDF simulator can load.

    Raises:
        URDFError: The URDF lacks one of the parts the fit moves (module docstring), a bar it
            resizes has no positive mass or positive-definite inertia, or the result holds a
            non-finite number.
    """
    urdf = load_urdf_xml(xml)
    upper_arm = patient.segment("upper_arm")
    forearm = patient.segment("forearm")
    hand = patient.segment("hand")
    l_ua, l_fa = upper_arm.length, forearm.length
    _set_z(_joint(urdf, "elbow_flexion"), -l_ua)
    _set_z(_joint(urdf, "elbow_actuator_joint"), -l_ua)
    _set_z(_joint(urdf, "upper_arm_cuff_joint"), -l_ua / 2.0)
    _set_z(_joint(urdf, "forearm_cuff_joint"), -FOREARM_CUFF_FRACTION * l_fa)
    _set_z(_joint(urdf, "hand_joint"), -(l_fa + hand.length))
    _resize_bar(_link(urdf, "upper_arm_link"), l_ua)
    _resize_bar(_link(urdf, "forearm_link"), l_fa)
    if attach_arm:
        robot = urdf.robot
        if any(link.name.startswith(PATIENT_PREFIX) for link in robot.links):
            raise URDFError("patient_upper_arm", "the URDF already carries a patient's arm")
        import yourdfpy

        robot.materials.append(_skin())
        for segment, parent, z, radius in (
            (upper_arm, "upper_arm_link", 0.0, 0.045),
            (forearm, "forearm_link", 0.0, 0.035),
            (hand, "forearm_link", -l_fa, 0.03),
        ):
            link = _patient_link(segment, radius)
            robot.links.append(link)
            robot.joints.append(
                yourdfpy.Joint(
                    name=f"{link.name}_joint",
                    type="fixed",
                    parent=parent,
                    child=link.name,
                    origin=_rpy(HUMAN_TO_EXO_RPY, (0.0, 0.0, z)),
                )
            )
    fitted = check_finite(_to_string(urdf, xml))
    return mirror_urdf(fitted) if patient.side == "left" else fitted


def arm_only_urdf(fitted_xml: str) -> str:
    """The same kinematic tree with every exoskeleton link made massless: the arm alone.

    Its Pinocchio model has the same joints, order and configuration layout as the combined
    model, so its inverse dynamics is the joint torque the arm alone needs (interaction torque).
    """
    urdf = load_urdf_xml(fitted_xml)
    for link in urdf.robot.links:
        if not link.name.startswith(PATIENT_PREFIX):
            link.inertial = None
    return check_finite(_to_string(urdf, fitted_xml))
