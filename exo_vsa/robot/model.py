"""``ExoModel``: the Pinocchio models of the exoskeleton (+ arm) and what the allocator needs."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from exo_vsa.actuator import DSOVSAParams
from exo_vsa.exceptions import ParameterError
from exo_vsa.robot.coupling import CoupledModel
from exo_vsa.robot.patient import Anthropometry


@dataclass(frozen=True, eq=False)
class ExoModel:
    """An exoskeleton (or any fixed-base serial arm) ready for dynamics and allocation.

    The combined model holds the exoskeleton and the patient's arm strapped into it; the
    actuated joints are revolute and come in Pinocchio's (kinematic) order. Compared and
    hashed by identity (it holds arrays and a mutable workspace). Motor inertia sits
    behind each actuator's spring and is not in ``model.armature`` (zero).

    Attributes:
        model: Pinocchio model, exoskeleton + arm (rigidly attached at the cuffs).
        data: Pinocchio workspace for ``model`` (mutable; the helpers below write into it).
        joint_names: Names of the actuated joints, in configuration order.
        actuator_params: One :class:`DSOVSAParams` per actuated joint, same order.
        hand_frame: Name of the hand (grip point) frame in ``model``.
        hand_frame_id: Its Pinocchio frame index.
        q_indices: ``idx_q`` of each actuated joint in the configuration vector.
        v_indices: ``idx_v`` of each actuated joint in the velocity vector.
        lower: Lower position limits of the actuated joints [rad] (this and the three limit
            arrays below are read-only).
        upper: Upper position limits [rad].
        effort: Effort limits [N·m] (the actuator's nominal torque for the exoskeleton).
        velocity: Velocity limits [rad/s] (the actuator's nominal speed for the exoskeleton).
        arm_model: The arm alone (every exoskeleton link massless), with the same joints, order
            and configuration layout as ``model``: ``pin.rnea(arm_model, arm_data, q, v, a)`` is
            the joint torque the exoskeleton exchanges with the arm (interaction torque) along
            ``q(t)``. None when no arm is attached (no cuffs, e.g. a UR5, or ``attach_arm=False``).
        arm_data: Pinocchio workspace for ``arm_model`` (or None).
        urdf_path: The URDF file the model was built from (before fitting), or None for text.
        urdf_xml: The exact URDF text of ``model`` (fitted, arm attached): rebuild visuals from it.
        patient: The patient the exoskeleton's lengths were fitted to (arm attached unless
            ``attach_arm=False``), or None: no cuffs (e.g. a UR5), or a URDF that already
            carries an arm (e.g. written by ``exo-vsa fit``; loaded unchanged).
        neutral_q: The default posture returned by :meth:`neutral` [rad] (a copy each call).
        coupling: The physical model the simulator integrates when the arm is attached: the
            exoskeleton and the arm as two chains joined by compliant cuffs, with the fit's
            misalignment (:class:`~exo_vsa.robot.coupling.CoupledModel`); ``model`` stays the
            controller's welded model. None without an arm.
    """

    model: pin.Model
    data: pin.Data
    joint_names: tuple[str, ...]
    actuator_params: tuple[DSOVSAParams, ...]
    hand_frame: str
    hand_frame_id: int
    q_indices: tuple[int, ...]
    v_indices: tuple[int, ...]
    lower: np.ndarray
    upper: np.ndarray
    effort: np.ndarray
    velocity: np.ndarray
    arm_model: pin.Model | None
    arm_data: pin.Data | None
    urdf_path: Path | None
    urdf_xml: str = field(repr=False)
    patient: Anthropometry | None
    neutral_q: np.ndarray = field(repr=False)
    coupling: CoupledModel | None = field(default=None, repr=False)

    @property
    def anthropometry(self) -> Anthropometry | None:
        """The body size the exoskeleton was fitted to (the ``patient`` field), or None."""
        return self.patient

    @property
    def is_exoskeleton(self) -> bool:
        """True for the shoulder/elbow exoskeleton with a patient's arm attached (its four
        joints in order and an ``arm_model``): what the arm-specific tasks need."""
        from exo_vsa.robot.loader import EXO_JOINTS

        return self.joint_names == EXO_JOINTS and self.arm_model is not None

    @property
    def n_actuated(self) -> int:
        """Number of actuated joints."""
        return len(self.joint_names)

    def neutral(self) -> np.ndarray:
        """A safe default configuration (nq,) [rad]: inside the limits, away from singularities.

        For the exoskeleton: 20 deg abduction, 30 deg flexion, no rotation, 90 deg elbow.
        For another arm: Pinocchio's neutral inside the limits, or, where the hand's linear
        Jacobian is near singular there (e.g. a UR5 stretched out at q = 0), the
        best-conditioned of a few seeded postures in the middle of the ranges.
        """
        return self.neutral_q.copy()

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.model.nq,) or not np.all(np.isfinite(q)):
            raise ParameterError("q", q, f"a finite array of shape ({self.model.nq},) [rad]")
        return q

    def hand_position(self, q: np.ndarray) -> np.ndarray:
        """Position of the hand frame in the world frame [m], (3,), at configuration ``q``."""
        q = self._check_q(q)
        pin.forwardKinematics(self.model, self.data, q)
        placement = pin.updateFramePlacement(self.model, self.data, self.hand_frame_id)
        return np.array(placement.translation)

    def hand_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Linear Jacobian of the hand frame, LOCAL_WORLD_ALIGNED, (3, nv) [m/rad]."""
        q = self._check_q(q)
        jacobian = pin.computeFrameJacobian(
            self.model, self.data, q, self.hand_frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        return np.array(jacobian[:3, :])

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalised gravity torque g(q) of the combined model [N·m], (nv,)."""
        q = self._check_q(q)
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, q))

    def interaction_torque(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Joint torque the arm alone needs to follow (q, v, a) [N·m], (nv,).

        This is the torque exchanged between exoskeleton and arm at the cuffs, mapped to the
        joints: the exoskeleton supplies it when the patient is passive.

        Raises:
            ParameterError: No arm is attached.
        """
        if self.arm_model is None or self.arm_data is None:
            raise ParameterError("arm_model", None, "a model with a patient's arm attached")
        q = self._check_q(q)
        return np.array(pin.rnea(self.arm_model, self.arm_data, q, np.asarray(v), np.asarray(a)))
