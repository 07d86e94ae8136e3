"""Fault injection as data: a list of scheduled :class:`Fault` records handed to the simulator.

Each fault acts where it would on the hardware:

- encoder faults (``encoder_dropout``, ``encoder_stuck``, ``encoder_noise``, ``encoder_nan``) on
  the reading of the output encoder or of one motor encoder, inside the compiled sensing step
  (:data:`exo_vsa.sim.kernel.JOINT` ``fault_*`` fields), before the cascade PI reads it;
- driver faults (``motor_power_loss``, ``current_saturation``) between the cascade PI's current
  command and the motor (``current_loss_*``, ``current_cap``);
- ``command_latency`` and ``command_jitter`` on the task's commands ``(q_eq, tau_ff)`` on their
  way to the controllers; ``allocator_timeout``: no solve returns, the last allocation is held;
- ``patient_push`` and ``patient_spasm``: joint torques added to the patient model's.

:class:`FaultSchedule` runs them: the simulator calls :meth:`FaultSchedule.apply` once a tick;
between fault starts and ends it costs one comparison, unless a command-path or patient fault
is active (then a few array operations in Python). Each start and end is a
:class:`~exo_vsa.safety.events.SafetyEvent` in ``sim.events`` (and ``metrics["events"]``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from exo_vsa.exceptions import ParameterError
from exo_vsa.safety.events import SafetyEvent

if TYPE_CHECKING:
    from exo_vsa.sim.simulator import Simulator

#: Fault kind -> what it does (``magnitude``'s meaning and default in brackets).
FAULT_KINDS: dict[str, str] = {
    "encoder_dropout": "the encoder reads 0 rad (its count lost)",
    "encoder_stuck": "the encoder holds its reading at the onset",
    "encoder_noise": "uniform noise on the reading [amplitude, rad; 0.05]",
    "encoder_nan": "the encoder reads NaN",
    "motor_power_loss": "the motor's driver delivers no current (motor 1, 2; 0: both)",
    "current_saturation": "the driver's current limit drops [A; 0.3]",
    "command_latency": "the task's commands reach the controller late [delay, s; 0.05]",
    "command_jitter": "the commands arrive late by a random delay [largest delay, s; 0.05]",
    "allocator_timeout": "no allocator solve returns: the last allocation is held",
    "patient_push": "the patient pushes on the joint: 50 ms rise, then held [torque, N·m; 100]",
    "patient_spasm": "a spasm: raised-cosine rise over 0.1 s, then held [torque, N·m; 60]",
}

_DEFAULT_MAGNITUDE = {
    "encoder_noise": 0.05,
    "current_saturation": 0.3,
    "command_latency": 0.05,
    "command_jitter": 0.05,
    "patient_push": 100.0,
    "patient_spasm": 60.0,
}
_SENSORS = {"output": 1, "motor_1": 2, "motor_2": 3}
_ENCODER_MODES = {"encoder_dropout": 1, "encoder_stuck": 1, "encoder_noise": 2, "encoder_nan": 3}
_COMMAND_PATH = ("command_latency", "command_jitter")
_PATIENT = ("patient_push", "patient_spasm")
#: Rise time of the patient's torque [s]: a voluntary push builds up over ~50 ms at the
#: fastest (a step in one tick is not a human force); a spasm over 0.1 s (chosen).
_RISE_TIME = {"patient_push": 0.05, "patient_spasm": 0.1}


@dataclass(frozen=True)
class Fault:
    """One scheduled fault.

    Attributes:
        kind: One of :data:`FAULT_KINDS`.
        joint: The actuated joint it acts on (the allocator's for ``allocator_timeout``: any).
        start: Onset [s].
        duration: How long it lasts [s] (inf: to the end of the run).
        magnitude: Kind-specific size (:data:`FAULT_KINDS`, SI); NaN for the default.
        sensor: For encoder faults: ``"output"``, ``"motor_1"`` or ``"motor_2"``.
        motor: For ``motor_power_loss``: 1, 2, or 0 for both.
        seed: Noise and jitter generator seed.
    """

    kind: str
    joint: str
    start: float
    duration: float = math.inf
    magnitude: float = math.nan
    sensor: str = "output"
    motor: int = 0
    seed: int = 1

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ParameterError("kind", self.kind, f"one of {sorted(FAULT_KINDS)}")
        if not (math.isfinite(self.start) and self.start >= 0.0):
            raise ParameterError("start", self.start, "a finite time >= 0 s")
        if not self.duration > 0.0:
            raise ParameterError("duration", self.duration, "> 0 s (inf: to the end)")
        if self.sensor not in _SENSORS:
            raise ParameterError("sensor", self.sensor, f"one of {sorted(_SENSORS)}")
        if self.motor not in (0, 1, 2):
            raise ParameterError("motor", self.motor, "1, 2 or 0 (both)")
        if not (math.isnan(self.magnitude) or math.isfinite(self.magnitude)):
            raise ParameterError("magnitude", self.magnitude, "a finite value or NaN")

    @property
    def size(self) -> float:
        """``magnitude``, or the kind's default (:data:`FAULT_KINDS`) when NaN."""
        if math.isnan(self.magnitude):
            return _DEFAULT_MAGNITUDE.get(self.kind, math.nan)
        return self.magnitude

    @property
    def end(self) -> float:
        """End time [s]."""
        return self.start + self.duration

    def patient_torque(self, t: float) -> float:
        """The torque a patient fault adds to its joint at time ``t`` [s] [N·m] (0 outside
        ``[start, end]`` and for the other kinds): ``size`` times a raised-cosine rise over
        the kind's rise time (:data:`_RISE_TIME`), then held. The one home of the law: the
        schedule injects it, the campaign attributes the cuff forces it causes to the
        patient (:mod:`exo_vsa.safety.campaign`)."""
        if self.kind not in _PATIENT or not self.start <= t <= self.end:
            return 0.0
        rise = min(1.0, (t - self.start) / _RISE_TIME[self.kind])
        return self.size * (0.5 - 0.5 * math.cos(math.pi * rise))

    def describe(self) -> dict[str, Any]:
        """JSON-ready description (the event details)."""
        out: dict[str, Any] = {"fault": self.kind, "duration": self.duration}
        if self.kind in _ENCODER_MODES:
            out["sensor"] = self.sensor
        if self.kind == "motor_power_loss":
            out["motor"] = self.motor
        if not math.isnan(self.size):
            out["magnitude"] = self.size
        return out


class FaultSchedule:
    """Runs a list of :class:`Fault` in a simulator (module docstring).

    Args:
        faults: The faults.
        joint_names: The simulator's actuated joints (validates each fault's joint).
        dt: The simulator's step [s] (the command delay buffer's period).

    Raises:
        ParameterError: A fault names a joint that is not actuated.
    """

    def __init__(self, faults: Sequence[Fault], joint_names: Sequence[str], dt: float) -> None:
        names = list(joint_names)
        for fault in faults:
            if fault.joint not in names:
                raise ParameterError("joint", fault.joint, f"one of the actuated joints {names}")
        self.faults = tuple(faults)
        self._joint = {fault: names.index(fault.joint) for fault in self.faults}
        self.dt = dt
        # every start and end, in time order: (time, starting, fault)
        changes = [(f.start, True, f) for f in self.faults]
        changes += [(f.end, False, f) for f in self.faults if math.isfinite(f.end)]
        self._changes = sorted(changes, key=lambda c: (c[0], not c[1]))
        self._next = 0
        self.active: list[Fault] = []
        self._python: list[Fault] = []  # active faults acting on the command path or patient
        self._history: list[tuple[np.ndarray, np.ndarray]] = []
        self._rng = np.random.default_rng(faults[0].seed if faults else 1)
        self.command_age = 0.0  # age of the commands passed on [s] (their time stamp's)

    def apply(
        self, sim: Simulator, t: float, q_eq: np.ndarray, torque_ff: np.ndarray, patient: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Start and end the faults due at ``t`` [s] and pass the commands ``(q_eq [rad],
        tau_ff [N·m])`` and the patient's torques [N·m] through the active ones."""
        changes = self._changes
        while self._next < len(changes) and changes[self._next][0] <= t + 1e-12:
            _, starting, fault = changes[self._next]
            self._next += 1
            (self._start if starting else self._stop)(sim, fault, t)
        if not self._python:
            return q_eq, torque_ff, patient
        return self._pass(t, q_eq, torque_ff, patient)

    # ------------------------------------------------------------------------------ events
    def _start(self, sim: Simulator, fault: Fault, t: float) -> None:
        self.active.append(fault)
        i, joint = self._joint[fault], sim.joints[self._joint[fault]]
        if fault.kind in _ENCODER_MODES:
            joint["fault_sensor"] = _SENSORS[fault.sensor]
            joint["fault_mode"] = _ENCODER_MODES[fault.kind]
            joint["fault_seed"] = fault.seed
            if fault.kind == "encoder_dropout":
                joint["fault_value"] = 0.0
            elif fault.kind == "encoder_stuck":
                joint["fault_value"] = math.nan  # the kernel holds the first faulty read
            else:
                joint["fault_value"] = fault.size if fault.kind == "encoder_noise" else 0.0
        elif fault.kind == "motor_power_loss":
            for motor in (1, 2):
                if fault.motor in (0, motor):
                    joint[f"current_loss_{motor}"] = 1.0
        elif fault.kind == "current_saturation":
            joint["current_cap"] = fault.size
        elif fault.kind == "allocator_timeout":
            sim.allocator_blocked = True
        else:
            self._python.append(fault)
            if fault.kind in _COMMAND_PATH:
                self._history.clear()
        sim.events.append(SafetyEvent("fault_start", sim.exo.joint_names[i], t, fault.describe()))

    def _stop(self, sim: Simulator, fault: Fault, t: float) -> None:
        if fault not in self.active:
            return
        self.active.remove(fault)
        joint = sim.joints[self._joint[fault]]
        if fault.kind in _ENCODER_MODES:
            joint["fault_sensor"] = joint["fault_mode"] = 0
        elif fault.kind == "motor_power_loss":
            joint["current_loss_1"] = joint["current_loss_2"] = 0.0
        elif fault.kind == "current_saturation":
            joint["current_cap"] = 0.0
        elif fault.kind == "allocator_timeout":
            sim.allocator_blocked = False
        else:
            self._python.remove(fault)
            self.command_age = 0.0
        sim.events.append(SafetyEvent("fault_end", fault.joint, t, {"fault": fault.kind}))

    # ------------------------------------------------------------------------------ per tick
    def _pass(
        self, t: float, q_eq: np.ndarray, torque_ff: np.ndarray, patient: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The command-path and patient faults (only while one is active)."""
        for fault in self._python:
            if fault.kind in _PATIENT:
                patient = patient.copy()
                patient[self._joint[fault]] += fault.patient_torque(t)
            else:
                # the commands of every joint travel in one message: all of them are late
                self._history.append((q_eq.copy(), torque_ff.copy()))
                delay = fault.size
                if fault.kind == "command_jitter":
                    delay = float(self._rng.uniform(0.0, fault.size))
                lag = min(len(self._history) - 1, round(delay / self.dt))
                q_eq, torque_ff = self._history[-1 - lag]
                self.command_age = lag * self.dt
                keep = round(fault.size / self.dt) + 1
                if len(self._history) > 2 * keep:
                    del self._history[:-keep]
        return q_eq, torque_ff, patient


__all__ = ["FAULT_KINDS", "Fault", "FaultSchedule"]
