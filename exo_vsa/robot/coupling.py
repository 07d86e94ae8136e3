"""The physical model: the exoskeleton and the patient's arm as two chains, joined by cuffs.

The controller's model (``ExoModel.model``) has the arm welded to the exoskeleton: what the
device's software believes, and what the tasks, the allocator and the gravity feed-forward use.
The simulator integrates this one instead (``ExoModel.coupling``): one Pinocchio model, built
from one URDF, with two chains from the same shoulder base ``base_link``:

- the exoskeleton chain, unchanged but for the misalignment
  (:class:`~exo_vsa.robot.misalignment.Misalignment`: the exoskeleton's shoulder joint
  centre and elbow axis moved, and optionally tilted, away from the anatomical ones);
- the arm chain ``arm_shoulder_abduction``, ``arm_shoulder_flexion``, ``arm_shoulder_rotation``
  (the glenohumeral ball joint as three revolute joints about the anatomical centre, the
  exoskeleton's axis sequence so that arm joint i is the anatomical twin of exoskeleton joint
  i) and ``arm_elbow_flexion``, carrying the patient's segments (Winter's table, the human
  model's frames, :mod:`exo_vsa.robot.fit`), massless between the shoulder joints.

Two cuff frames on each chain: ``upper_arm_cuff`` / ``forearm_cuff`` on the exoskeleton
(its cuffs) and ``arm_upper_arm_cuff`` / ``arm_forearm_cuff`` on the arm (the patch of skin
the cuff is strapped to). The arm's cuff frames are placed where the exoskeleton's are at the
donning posture (:data:`DONNING_Q`, the exoskeleton's neutral posture, arm at the same joint
angles): the cuffs are at rest there. Without misalignment the two chains then coincide at
every posture and the cuffs are at rest whenever the joint angles agree.

The patient's passive joint properties and muscles (:mod:`exo_vsa.patients`) act on the arm's
joints; the cuff spring-dampers (:mod:`exo_vsa.sim.cuffs`) on both chains through Pinocchio's
frame Jacobians.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from lxml import etree

from exo_vsa.exceptions import URDFError
from exo_vsa.robot.misalignment import Misalignment
from exo_vsa.robot.urdf_guard import parse_xml

#: The exoskeleton's joints and their arm twins, in kinematic order.
EXO_CHAIN = ("shoulder_abduction", "shoulder_flexion", "shoulder_rotation", "elbow_flexion")
#: Prefix of the arm chain's joints, links and frames.
ARM_PREFIX = "arm_"
#: Cuff names (metrics keys) and their exoskeleton frames.
CUFFS = ("upper_arm", "forearm")
#: Posture at which the cuffs are strapped on (at rest) [rad]: the exoskeleton's neutral.
DONNING_Q = (0.349066, 0.523599, 0.0, 1.570796)
#: The exoskeleton links of the chain and their arm twins.
_LINK_TWINS = {
    "shoulder_abduction_link": "arm_shoulder_abduction_link",
    "shoulder_flexion_link": "arm_shoulder_flexion_link",
    "upper_arm_link": "arm_upper_arm_link",
    "forearm_link": "arm_forearm_link",
}
#: Fixed frames copied onto the arm chain (name on the exoskeleton -> name on the arm).
_FRAME_TWINS = {
    "upper_arm_cuff_joint": "arm_upper_arm_cuff",
    "forearm_cuff_joint": "arm_forearm_cuff",
    "hand_joint": "arm_hand",
}


@dataclass(frozen=True, eq=False)
class CoupledModel:
    """Exoskeleton and arm as two chains of one Pinocchio model (module docstring).

    Attributes:
        model: The Pinocchio model (both chains; nq = nv = 8 for the default exoskeleton).
        xml: Its URDF text (what ``exo-vsa fit --misalignment`` writes).
        exo_q: ``idx_q`` of the exoskeleton's joints (EXO_CHAIN order).
        exo_v: ``idx_v`` of the exoskeleton's joints.
        arm_q: ``idx_q`` of the arm's joints (same order: arm joint i twins exo joint i).
        arm_v: ``idx_v`` of the arm's joints.
        cuffs: Cuff names (:data:`CUFFS`).
        exo_frames: Frame ids of the exoskeleton's cuffs, one per cuff.
        arm_frames: Frame ids of the arm's cuff patches, one per cuff.
        hand_frame_id: The exoskeleton's hand frame (the tasks' hand).
        arm_hand_frame_id: The arm's hand frame (the patient's grip point).
        misalignment: The offsets built in.
        side: ``"right"`` or ``"left"``.
        arm_chain: The arm alone (4 dofs, anatomical; its gravity is ``g_arm``).
        donning_q: :data:`DONNING_Q` as an array [rad].
    """

    model: pin.Model
    xml: str = field(repr=False)
    exo_q: tuple[int, ...]
    exo_v: tuple[int, ...]
    arm_q: tuple[int, ...]
    arm_v: tuple[int, ...]
    cuffs: tuple[str, ...]
    exo_frames: tuple[int, ...]
    arm_frames: tuple[int, ...]
    hand_frame_id: int
    arm_hand_frame_id: int
    misalignment: Misalignment
    side: str
    arm_chain: pin.Model
    donning_q: np.ndarray = field(repr=False)

    def full_q(
        self, q_exo: np.ndarray, q_arm: np.ndarray | None = None, out: np.ndarray | None = None
    ) -> np.ndarray:
        """The model's configuration (nq,) [rad] from the exoskeleton's joint angles and the
        arm's (default: the same angles); written into ``out`` (nq,) if given (its other
        entries kept)."""
        q = pin.neutral(self.model) if out is None else out
        q[list(self.exo_q)] = q_exo
        q[list(self.arm_q)] = q_exo if q_arm is None else q_arm
        return q

    def cuff_error(self, q: np.ndarray) -> np.ndarray:
        """Pose of each exoskeleton cuff relative to its skin patch (n_cuffs, 6): position [m]
        in the world frame, then the rotation vector ``log3(R_arm^T R_exo)`` [rad] in the
        patch's frame."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, q)
        out = np.empty((len(self.cuffs), 6))
        for c, (fe, fa) in enumerate(zip(self.exo_frames, self.arm_frames, strict=True)):
            exo, arm = data.oMf[fe], data.oMf[fa]
            out[c, :3] = exo.translation - arm.translation
            out[c, 3:] = pin.log3(arm.rotation.T @ exo.rotation)
        return out


def _mirror(vector: tuple[float, float, float], side: str, pseudo: bool) -> list[float]:
    """A misalignment vector in the mirrored model's frames (left arm): offsets (x, -y, z),
    rpy tilts (-roll, pitch, -yaw)."""
    x, y, z = vector
    if side != "left":
        return [x, y, z]
    return [-x, y, -z] if pseudo else [x, -y, z]


def _shift(joint: etree._Element, offset: list[float], tilt: list[float] | None) -> None:
    origin = joint.find("origin")
    if origin is None:
        origin = etree.SubElement(joint, "origin")
    xyz = [float(v) for v in (origin.get("xyz") or "0 0 0").split()]
    origin.set("xyz", " ".join(repr(a + b) for a, b in zip(xyz, offset, strict=True)))
    if tilt is not None and any(tilt):
        rpy = [float(v) for v in (origin.get("rpy") or "0 0 0").split()]
        rotation = pin.rpy.rpyToMatrix(np.array(rpy)) @ pin.rpy.rpyToMatrix(np.array(tilt))
        origin.set("rpy", " ".join(repr(float(v)) for v in pin.rpy.matrixToRpy(rotation)))


def two_chain_urdf(welded_xml: str, misalignment: Misalignment, side: str) -> str:
    """The fitted, welded URDF (``fit.fit_urdf(..., attach_arm=True)``) rewritten as two
    chains (module docstring); the arm's cuff frames still at the exoskeleton's nominal cuff
    places (:func:`build_coupled_model` moves them to the donning posture).

    Raises:
        URDFError: A joint or link the rewrite needs is missing.
    """
    root = parse_xml(welded_xml, "fitted urdf")
    joints = {j.get("name"): j for j in root.findall("joint")}
    for name in (*EXO_CHAIN, *_FRAME_TWINS):
        if name not in joints:
            raise URDFError(f"joint '{name}'", "missing: needed for the arm's own chain")
    # 1. the patient's segments move from the exoskeleton's links to the arm chain's
    for joint in joints.values():
        child = joint.find("child").get("link")
        parent = joint.find("parent")
        if child.startswith("patient_") and parent.get("link") in _LINK_TWINS:
            parent.set("link", _LINK_TWINS[parent.get("link")])
    # 2. the arm chain: the exoskeleton's revolute joints copied, between massless links
    for link in _LINK_TWINS.values():
        root.append(etree.Element("link", name=link))
    for name in EXO_CHAIN:
        twin = copy.deepcopy(joints[name])
        twin.set("name", ARM_PREFIX + name)
        for end in ("parent", "child"):
            node = twin.find(end)
            node.set("link", _LINK_TWINS.get(node.get("link"), node.get("link")))
        for extra in twin.findall("dynamics"):
            twin.remove(extra)
        root.append(twin)
    for name, frame in _FRAME_TWINS.items():
        twin = copy.deepcopy(joints[name])
        twin.set("name", f"{frame}_joint")
        parent = twin.find("parent")
        parent.set("link", _LINK_TWINS[parent.get("link")])
        twin.find("child").set("link", frame)
        root.append(etree.Element("link", name=frame))
        root.append(twin)
    # 3. the misalignment: the exoskeleton's joints move, the anatomy stays
    m = misalignment
    shoulder = _mirror(m.shoulder, side, False)
    _shift(joints["shoulder_abduction"], shoulder, _mirror(m.shoulder_tilt, side, True))
    elbow = _mirror(m.elbow, side, False)
    _shift(joints["elbow_flexion"], elbow, _mirror(m.elbow_tilt, side, True))
    if "elbow_actuator_joint" in joints:
        _shift(joints["elbow_actuator_joint"], elbow, None)
    # transmissions last (URDF order is free, but keep the file readable)
    for transmission in root.findall("transmission"):
        root.remove(transmission)
        root.append(transmission)
    etree.indent(root, space="  ")
    text: bytes = etree.tostring(root, xml_declaration=True, encoding="utf-8")
    return text.decode("utf-8") + "\n"


def _set_origin(root: etree._Element, joint_name: str, placement: pin.SE3) -> None:
    for joint in root.findall("joint"):
        if joint.get("name") == joint_name:
            origin = joint.find("origin")
            origin.set("xyz", " ".join(repr(float(v)) for v in placement.translation))
            rpy = pin.rpy.matrixToRpy(placement.rotation)
            origin.set("rpy", " ".join(repr(float(v)) for v in rpy))
            return
    raise URDFError(f"joint '{joint_name}'", "missing")  # pragma: no cover - written above


def _indices(model: pin.Model, names: tuple[str, ...]) -> tuple[tuple[int, ...], tuple[int, ...]]:
    ids = [model.getJointId(name) for name in names]
    return (
        tuple(int(model.joints[j].idx_q) for j in ids),
        tuple(int(model.joints[j].idx_v) for j in ids),
    )


def build_coupled_model(
    welded_xml: str, misalignment: Misalignment, side: str, hand_frame: str
) -> CoupledModel:
    """The two-chain model of a fitted, welded URDF (module docstring).

    Args:
        welded_xml: The fitted URDF with the arm attached (already mirrored for the left).
        misalignment: Offsets of the exoskeleton's joints from the anatomical ones.
        side: ``"right"`` or ``"left"`` (the misalignment is mirrored with the model).
        hand_frame: The exoskeleton's hand frame name.
    """
    root = parse_xml(two_chain_urdf(welded_xml, misalignment, side), "two-chain urdf")
    text = etree.tostring(root, encoding="unicode")
    model = pin.buildModelFromXML(text)
    data = model.createData()
    exo_q, _ = _indices(model, EXO_CHAIN)
    arm_q, _ = _indices(model, tuple(ARM_PREFIX + n for n in EXO_CHAIN))
    q = pin.neutral(model)
    q[list(exo_q)] = DONNING_Q
    q[list(arm_q)] = DONNING_Q
    pin.framesForwardKinematics(model, data, q)
    # strap the cuffs on at the donning posture: each skin patch where its cuff is
    for cuff in CUFFS:
        exo_frame = model.getFrameId(f"{cuff}_cuff")
        arm_frame = model.getFrameId(f"{ARM_PREFIX}{cuff}_cuff")
        parent = model.frames[arm_frame].parentJoint
        local = data.oMi[parent].inverse() * data.oMf[exo_frame]
        _set_origin(root, f"{ARM_PREFIX}{cuff}_cuff_joint", local)
    etree.indent(root, space="  ")
    xml = etree.tostring(root, xml_declaration=True, encoding="utf-8").decode("utf-8") + "\n"
    model = pin.buildModelFromXML(xml)
    exo_q, exo_v = _indices(model, EXO_CHAIN)
    arm_q, arm_v = _indices(model, tuple(ARM_PREFIX + n for n in EXO_CHAIN))
    arm_names = [model.names[model.getJointId(ARM_PREFIX + n)] for n in EXO_CHAIN]
    exo_ids = [model.getJointId(n) for n in EXO_CHAIN]
    arm_chain = pin.buildReducedModel(model, exo_ids, pin.neutral(model))
    if [arm_chain.names[j] for j in range(1, arm_chain.njoints)] != arm_names:
        raise URDFError("arm chain", f"unexpected joint order {list(arm_chain.names)}")
    return CoupledModel(
        model=model,
        xml=xml,
        exo_q=exo_q,
        exo_v=exo_v,
        arm_q=arm_q,
        arm_v=arm_v,
        cuffs=CUFFS,
        exo_frames=tuple(int(model.getFrameId(f"{c}_cuff")) for c in CUFFS),
        arm_frames=tuple(int(model.getFrameId(f"{ARM_PREFIX}{c}_cuff")) for c in CUFFS),
        hand_frame_id=int(model.getFrameId(hand_frame)),
        arm_hand_frame_id=int(model.getFrameId(f"{ARM_PREFIX}hand")),
        misalignment=misalignment,
        side=side,
        arm_chain=arm_chain,
        donning_q=np.array(DONNING_Q),
    )


__all__ = [
    "ARM_PREFIX",
    "CUFFS",
    "DONNING_Q",
    "EXO_CHAIN",
    "CoupledModel",
    "build_coupled_model",
    "two_chain_urdf",
]
