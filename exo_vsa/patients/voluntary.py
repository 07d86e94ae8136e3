"""Voluntary effort: the patient tries to follow a task-given intent, weakened by impairment.

The healthy controller is a joint-space PD toward the intended posture plus the patient's own
arm-weight compensation (people hold up their own arm), saturated at the joint's strength; an
impairment level ``s`` in [0, 1] scales it by ``1 - s`` (0 = unimpaired, 1 = paralysed):

.. math::
    \\tau = (1 - s)\\,\\mathrm{sat}_{\\tau_{max}}\\big(K_p (q^* - q) + K_d (\\dot q^* - \\dot q)
            + g_{arm}(q)\\big)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from exo_vsa._numba import records
from exo_vsa.patients.kernels import VOLUNTARY_JOINT, voluntary_torque
from exo_vsa.patients.model import PatientModel
from exo_vsa.validation import check_joint_count, check_state, per_joint, scalar

#: ``intent(t) -> (q_desired [rad], v_desired [rad/s])``, both (n,), read-only.
Intent = Callable[[float], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class VoluntaryParams:
    """The unimpaired patient's joint controller and strength, per actuated joint.

    Attributes:
        stiffness: PD position gain K_p [N·m/rad]. Default (40, 40, 20, 25): the arm's joint
            stiffness during reaching is 10-50 N·m/rad at the shoulder and 5-30 N·m/rad at the
            elbow (Gomi & Kawato, Biol. Cybern. 76, 1997; Mussa-Ivaldi et al., J. Neurosci. 5,
            1985, static hand stiffness 300-900 N/m).
        damping: PD velocity gain K_d [N·m·s/rad]. Default (4, 4, 2, 2.5): joint viscosity
            during movement ~10 % of the stiffness in seconds (Gomi & Kawato 1997: 1-5
            N·m·s/rad).
        strength: Torque saturation tau_max [N·m]. Default (45, 55, 35, 60): healthy adult
            isometric maxima (Harbo et al., Eur. J. Appl. Physiol. 112, 2012: shoulder flexion
            ~55, abduction ~45, rotation ~35, elbow flexion ~60 N·m for adult men).
        compensate_gravity: The patient supports their own arm weight (g of the arm-alone model,
            Pinocchio), also scaled by ``1 - impairment``. Default True.
    """

    stiffness: tuple[float, ...] = (40.0, 40.0, 20.0, 25.0)
    damping: tuple[float, ...] = (4.0, 4.0, 2.0, 2.5)
    strength: tuple[float, ...] = (45.0, 55.0, 35.0, 60.0)
    compensate_gravity: bool = True
    _arrays: dict[str, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        arrays = {
            "stiffness": per_joint("stiffness", self.stiffness),
            "damping": per_joint("damping", self.damping),
            "strength": per_joint("strength", self.strength),
        }
        for name, array in arrays.items():
            check_joint_count(name, array, arrays["stiffness"].size)
        object.__setattr__(self, "_arrays", arrays)

    def array(self, name: str) -> np.ndarray:
        """A per-joint parameter as a float array (shared: do not modify)."""
        return self._arrays[name]


class VoluntaryEffort(PatientModel):
    """The patient's own muscles tracking an intent, scaled by ``1 - impairment``.

    Args:
        impairment: 0 (none) .. 1 (paralysed) [-].
        intent: ``intent(t) -> (q_desired, v_desired)`` [rad, rad/s]; tasks pass their joint
            reference. None: hold the posture at reset (``v_desired = 0``).
        params: Controller and strength (defaults cite their sources).

    Raises:
        ParameterError: ``impairment`` outside [0, 1].
    """

    name = "voluntary"

    def __init__(
        self,
        impairment: float = 0.5,
        intent: Intent | None = None,
        params: VoluntaryParams | None = None,
    ) -> None:
        self.impairment = scalar("impairment", impairment, 0.0, 1.0)
        self.intent = intent
        self.params = params or VoluntaryParams()
        self._gain = 1.0 - self.impairment
        self._kp = self.params.array("stiffness")
        self._kd = self.params.array("damping")
        self._strength = self.params.array("strength")
        n = self._kp.size
        self._out = np.zeros(n)
        self._zeros = np.zeros(n)
        self._rows = records(VOLUNTARY_JOINT, n)
        self._rows["stiffness"], self._rows["damping"] = self._kp, self._kd
        self._rows["strength"] = self._strength
        self._hold_q = np.zeros(n)
        self._hold_v = np.zeros(n)
        self._arm: tuple[Any, Any] | None = None

    def reset(self, exo: Any) -> None:
        n = len(exo.joint_names)
        check_joint_count("stiffness", self._kp, n)
        self._hold_q = np.array(exo.neutral(), dtype=float)
        self._hold_v = np.zeros(n)
        arm_model = getattr(exo, "arm_model", None)
        if self.params.compensate_gravity and arm_model is not None:
            self._arm = (arm_model, arm_model.createData())
        else:
            self._arm = None

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        out = self._out
        if self._gain == 0.0:
            out[:] = 0.0
            return out
        if self.intent is None:
            q_des, v_des = self._hold_q, self._hold_v
        else:
            q_des, v_des = self.intent(t)
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        q_des, v_des = np.asarray(q_des, dtype=float), np.asarray(v_des, dtype=float)
        n = out.shape[0]
        check_state(q, v, n)
        check_state(q_des, v_des, n, "intent")
        if self._arm is not None:
            gravity = pin.computeGeneralizedGravity(self._arm[0], self._arm[1], q)
        else:
            gravity = self._zeros
        voluntary_torque(self._rows, self._gain, q, v, q_des, v_des, gravity, out)
        return out
