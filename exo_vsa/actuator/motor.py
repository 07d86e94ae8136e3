"""Brushless motor + current driver of one DSO-VSA input: frozen parameters and pure functions.

The driver is an ideal current source (its current loop is far faster than the 1 kHz control
tick) that saturates the commanded current at the motor's continuous current and at what its
supply voltage can push against the back-EMF: ``i in [(-V - k_e w)/R, (V - k_e w)/R]``
(:func:`exo_vsa.actuator.laws.current_window`, k_e = torque_constant in SI). The shaft torque
is ``torque_constant * current`` minus friction (viscous + smoothed Coulomb). Units: A, N·m,
rad/s, kg·m^2, V, Ohm.

Torque-speed envelope: the shaft torque is the continuous torque up to the corner speed
``(V - R i_cont) / k_e`` and falls linearly to zero at the no-load speed ``V / k_e``. The
defaults put the no-load speed 10 % above ``max_speed`` (the rated speed at ~91 % of no-load,
the ratio of maxon's catalogue nominal points) and the corner where the continuous torque
gives the motor's rated power (150 W, 80 W): the actuator's mechanical power is then bounded by
230 W.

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

from exo_vsa.actuator import laws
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
        supply_voltage: Driver supply voltage [V]; ``inf`` (the default): no voltage limit.
        resistance: Winding (terminal) resistance [Ohm].
    """

    name: str
    rotor_inertia: float
    torque_constant: float
    continuous_current: float
    max_speed: float
    viscous_friction: float
    coulomb_friction: float
    friction_speed: float = 1.0
    supply_voltage: float = math.inf
    resistance: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "name":
                continue
            value = getattr(self, f.name)
            if f.name == "supply_voltage" and value == math.inf:
                continue
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ParameterError(f.name, value, "a finite real number")
            positive = f.name not in ("viscous_friction", "coulomb_friction")
            if (positive and value <= 0.0) or value < 0.0:
                raise ParameterError(f.name, value, "a value > 0" if positive else ">= 0")

    @property
    def continuous_torque(self) -> float:
        """Continuous shaft torque ``torque_constant * continuous_current`` [N·m]."""
        return self.torque_constant * self.continuous_current

    @property
    def no_load_speed(self) -> float:
        """Speed [rad/s] where the back-EMF equals the supply, ``V / k_e`` (inf: no limit)."""
        return self.supply_voltage / self.torque_constant

    @property
    def corner_speed(self) -> float:
        """Highest speed [rad/s] at which the driver still reaches the continuous current,
        ``(V - R i_cont) / k_e``."""
        return (
            self.supply_voltage - self.resistance * self.continuous_current
        ) / self.torque_constant

    @property
    def peak_power(self) -> float:
        """Largest shaft power [W] of the torque-speed envelope (friction excluded): at the
        corner if it lies above half the no-load speed, else ``V^2 / (4 R)``."""
        if self.supply_voltage == math.inf:
            return math.inf
        corner = self.corner_speed
        if corner >= 0.5 * self.no_load_speed:
            return self.continuous_torque * corner
        return self.supply_voltage**2 / (4.0 * self.resistance)


def _winding(
    torque_constant: float, current: float, max_speed: float, power: float
) -> tuple[float, float]:
    """``(supply_voltage [V], resistance [Ohm])`` putting the no-load speed 10 % above
    ``max_speed`` [rad/s] and the corner of the torque-speed envelope at the rated ``power``
    [W] with the continuous ``current`` [A] (module docstring)."""
    voltage = torque_constant * 1.1 * max_speed
    corner = power / (torque_constant * current)
    return voltage, (voltage - torque_constant * corner) / current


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
    * supply_voltage 52.0 V, resistance 2.71 Ohm (:func:`_winding`): with k_t = 0.105 the
      motor reaches 4300 rpm only above 47.3 V of back-EMF (the 24 V winding class of k_t is
      inconsistent with the rated speed), so the supply is set for a no-load speed 10 % above
      4300 rpm, and the resistance so that the continuous torque is available up to 404 rad/s:
      0.3713 N·m x 404 rad/s = the rated 150 W (the envelope's peak power).
    """
    current = 55.7 * (2.0 / 3.0) / 100.0 / 0.105
    voltage, resistance = _winding(0.105, current, 4300.0 * _RPM, 150.0)
    return MotorParams(
        name="Maxon EC frameless DT50-M 150 W",
        rotor_inertia=5.0e-5,
        torque_constant=0.105,
        continuous_current=current,
        max_speed=4300.0 * _RPM,
        viscous_friction=1.0e-5,
        coulomb_friction=0.01,
        supply_voltage=voltage,
        resistance=resistance,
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
    * supply_voltage 57.2 V, resistance 4.63 Ohm (:func:`_winding`): no-load speed 10 % above
      2150 rpm (52.0 V of back-EMF at 2150 rpm), continuous torque up to 215.5 rad/s,
      0.3713 N·m x 215.5 rad/s = the rated 80 W.
    """
    current = 55.7 * (1.0 / 3.0) / 50.0 / 0.231
    voltage, resistance = _winding(0.231, current, 2150.0 * _RPM, 80.0)
    return MotorParams(
        name="Maxon EC 60 flat 80 W",
        rotor_inertia=8.3e-5,
        torque_constant=0.231,
        continuous_current=current,
        max_speed=2150.0 * _RPM,
        viscous_friction=2.0e-5,
        coulomb_friction=0.012,
        supply_voltage=voltage,
        resistance=resistance,
    )


def saturate_current(motor: MotorParams, current: float, rate: float = 0.0) -> float:
    """Driver: commanded current [A] clipped to +-continuous_current [A] and to what the supply
    can push against the back-EMF at shaft rate ``rate`` [rad/s]
    (:func:`exo_vsa.actuator.laws.current_window`; floats only)."""
    low, high = laws.current_window(
        motor.continuous_current,
        motor.supply_voltage,
        motor.resistance,
        motor.torque_constant,
        float(rate),
    )
    return float(min(max(current, low), high))


def friction_torque(motor: MotorParams, rate: float) -> float:
    """Friction torque [N·m] opposing a shaft rate [rad/s]: viscous + tanh-smoothed Coulomb."""
    return motor.viscous_friction * rate + motor.coulomb_friction * math.tanh(
        rate / motor.friction_speed
    )


def shaft_torque(motor: MotorParams, current: float, rate: float) -> float:
    """Net shaft torque [N·m] at a current command [A] and shaft rate [rad/s].

    The driver saturates the current; friction opposes the rate.
    """
    return motor.torque_constant * saturate_current(motor, current, rate) - friction_torque(
        motor, rate
    )
