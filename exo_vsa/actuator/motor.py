"""Brushless motor + current driver of one DSO-VSA input: frozen parameters and pure functions.

The driver is an ideal current source (its current loop is far faster than the 1 kHz control
tick) that saturates the commanded current at the motor's continuous current. The shaft torque
is ``torque_constant * current`` minus friction (viscous + smoothed Coulomb). Units: A, N·m,
rad/s, kg·m^2.

How the actuator's two ratings come out of these figures (reference section 5; they are separate
operating points):

* Nominal torque: output link held, rigid mode, both motors at their continuous current. With the
  2:1 ring:sun share the output torque is ``min(|n1| tau_1 / alpha, n2 tau_2 / (1 - alpha))``
  with ``tau_i = torque_constant_i * continuous_current_i`` (friction is zero at rest), i.e.
  55.7 N·m when each motor delivers 0.3713 N·m.
* Nominal speed: constant stiffness, unloaded output, the controller's speed saturation at each
  motor's ``max_speed``: ``min(max_speed_1/|n1|, max_speed_2/n2)`` = 43 rpm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from exo_vsa.exceptions import ParameterError

_RPM = 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class MotorParams:
    """One motor and its driver (SI units).

    Attributes:
        name: Catalogue designation (for reports).
        rotor_inertia: Rotor inertia [kg·m^2].
        torque_constant: Torque constant [N·m/A].
        continuous_current: Continuous (thermal) current, the driver's current limit [A].
        max_speed: Speed limit the controller saturates the motor rate to [rad/s].
        viscous_friction: Viscous friction coefficient [N·m·s/rad].
        coulomb_friction: Coulomb friction torque [N·m].
        friction_speed: Speed [rad/s] over which the Coulomb term is smoothed (tanh).
    """

    name: str
    rotor_inertia: float
    torque_constant: float
    continuous_current: float
    max_speed: float
    viscous_friction: float
    coulomb_friction: float
    friction_speed: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "name":
                continue
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ParameterError(f.name, value, "a finite real number")
            positive = f.name not in ("viscous_friction", "coulomb_friction")
            if (positive and value <= 0.0) or value < 0.0:
                raise ParameterError(f.name, value, "a value > 0" if positive else ">= 0")

    @property
    def continuous_torque(self) -> float:
        """Continuous shaft torque ``torque_constant * continuous_current`` [N·m]."""
        return self.torque_constant * self.continuous_current


def m1_dt50() -> MotorParams:
    """M1, ring gear: Maxon EC frameless DT50-M, 150 W class (catalogue-class figures).

    * rotor_inertia 5.0e-5 kg·m^2: DT50 frameless rotors (50 mm, ~25 mm stack) are in the
      300-600 g·cm^2 class; 500 g·cm^2 taken.
    * torque_constant 0.105 N·m/A: the 24 V winding class of the DT50-M (~0.1 N·m/A).
    * continuous_current 3.536 A: gives 0.3713 N·m continuous, the figure that makes the
      ring carry 2/3 of 55.7 N·m through |n1| = 100 (reference section 2); inside the DT50-M's
      ~0.4 N·m continuous-torque class.
    * max_speed 4300 rpm: rated speed; 4300/|n1| = 43 rpm is the actuator's nominal speed.
    * friction: no-load current ~0.1 A -> ~0.01 N·m Coulomb; viscous 1e-5 N·m·s/rad
      (~4.5 mN·m at rated speed, the order of maxon's speed-dependent losses).
    """
    return MotorParams(
        name="Maxon EC frameless DT50-M 150 W",
        rotor_inertia=5.0e-5,
        torque_constant=0.105,
        continuous_current=55.7 * (2.0 / 3.0) / 100.0 / 0.105,
        max_speed=4300.0 * _RPM,
        viscous_friction=1.0e-5,
        coulomb_friction=0.01,
    )


def m2_ec60() -> MotorParams:
    """M2, sun gear: Maxon EC 60 flat, 80 W class (catalogue-class figures).

    * rotor_inertia 8.3e-5 kg·m^2: EC 60 flat rotors are in the 800-1200 g·cm^2 class
      (external rotor), lower end taken for the 80 W rating.
    * torque_constant 0.231 N·m/A: the EC 60 flat 24 V winding class.
    * continuous_current 1.607 A: gives 0.3713 N·m continuous, so the sun carries 1/3 of
      55.7 N·m through n2 = 50 (equal motor torques, reference section 2).
    * max_speed 2150 rpm: the controller's limit; 2150/n2 = 43 rpm, so both motors reach their
      limits together at the nominal speed (a balanced design); it is also what limits the
      pivot rate (both motors turn at 50x the pivot rate during a pure stiffness change).
    * friction: 0.012 N·m Coulomb (no-load current class), viscous 2e-5 N·m·s/rad.
    """
    return MotorParams(
        name="Maxon EC 60 flat 80 W",
        rotor_inertia=8.3e-5,
        torque_constant=0.231,
        continuous_current=55.7 * (1.0 / 3.0) / 50.0 / 0.231,
        max_speed=2150.0 * _RPM,
        viscous_friction=2.0e-5,
        coulomb_friction=0.012,
    )


def saturate_current(motor: MotorParams, current: float) -> float:
    """Driver: commanded current [A] clipped to +-continuous_current [A] (floats only)."""
    limit = motor.continuous_current
    if current > limit:
        return limit
    if current < -limit:
        return -limit
    return current


def friction_torque(motor: MotorParams, rate: float) -> float:
    """Friction torque [N·m] opposing a shaft rate [rad/s]: viscous + tanh-smoothed Coulomb."""
    return motor.viscous_friction * rate + motor.coulomb_friction * math.tanh(
        rate / motor.friction_speed
    )


def shaft_torque(motor: MotorParams, current: float, rate: float) -> float:
    """Net shaft torque [N·m] at a current command [A] and shaft rate [rad/s].

    The driver saturates the current; friction opposes the rate.
    """
    return motor.torque_constant * saturate_current(motor, current) - friction_torque(motor, rate)
