r"""The paper's coupled baseline, the HVSA: a variable-lever VSA whose stiffness depends on the
deflection (Table II row: 0.070-2.200 N·m/deg, ±30 deg, 8.5 N·m, 0.16 s, 0.86 J).

Law (derived). A lever of effective arm :math:`r` turns with the output by the deflection
:math:`\phi`; its tip drives a spring pair of stiffness :math:`K` whose force acts along a fixed
line, normal to the arm at :math:`\phi = 0`. The tip moves along that line by
:math:`r \sin\phi`, so the spring stores :math:`E = \tfrac12 K r^2 \sin^2\phi`, its force
:math:`F = K r \sin\phi` acts at the moment arm :math:`r \cos\phi`, and

.. math::

    \tau = -\frac{\partial E}{\partial \phi} = -K r^2 \sin\phi \cos\phi
           = -\tfrac12 k_0 \sin 2\phi, \qquad
    \frac{\partial \tau}{\partial \phi} = -K r^2 \cos 2\phi = -k_0 \cos 2\phi

(on the link; :math:`k_0 = K r^2` the stiffness at zero deflection). The stiffness therefore
falls with the deflection (2 % at 6 deg, 13 % at 15 deg): the design is coupled. The pivot sets
the arm, linear in its travel, :math:`r(l_s) = r_{min} + (r_{max} - r_{min}) l_s / l_t`
(:func:`exo_vsa.actuator.laws.hvsa_arm`), and since :math:`E` depends on the pivot the load
back-drives it with :math:`-\partial E / \partial\theta_{pivot}` (the same helper as the
DSO-VSA's, :func:`exo_vsa.actuator.laws.pivot_force`, with :math:`g = \sin^2\phi`). The spring's
travel :math:`h` bounds the deflection at :math:`\arcsin(h / r)` (and the 30 deg stop), so the
torque envelope is :math:`\min(\tfrac12 k_0 \sin 2\phi_{max}, \tau_{nom})`.

Parameters (:class:`HVSAParams`), from the Table II row: the DSO-VSA's springs
(:math:`K` = 81.7 N/mm, so only the lever differs); :math:`r_{min}, r_{max}` so that
:math:`K r^2` spans 0.070-2.200 N·m/deg (7.01-39.28 mm); :math:`h` so that
:math:`\tfrac12 K h^2` = 0.86 J (4.59 mm); the 30 deg stop; gear ratios 55.7/8.5 = 6.55x below
the DSO-VSA's so the same motors' continuous torque gives the nominal 8.5 N·m and the pivot can
turn at up to 29.5 rad/s; the pivot loop's limits (:func:`hvsa_gains`) calibrated for the
0.16 s stiffness variation time (the 90 % rise of the full pivot step, as for the DSO-VSA).
The same DTM, pivot mechanism, motors and cascade PI: only the spring law, the lever and the
ratios differ.

Holding a constant stiffness needs the pivot to follow the deflection
(:math:`k_0(l_s) = \delta_d / \cos 2\phi`): :class:`CoupledCascadePI` does so with the same
cascade structure, and the pivot motion and the torque ripple it causes are what the decoupling
experiment compares. Sign convention as :mod:`exo_vsa.actuator.dynamics` (torque on the link).
Units SI (m, rad, N·m, N·m/rad, J, s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from exo_vsa.actuator import laws
from exo_vsa.actuator.controller import CascadeGains, CascadePI
from exo_vsa.actuator.dynamics import DSOVSA, DynamicsParams
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.actuator.records import LAW_COUPLED, pack_actuator
from exo_vsa.exceptions import ParameterError
from exo_vsa.units import to_nm_per_deg

_DEG = math.pi / 180.0
#: Table II, HVSA: stiffness range [N·m/rad], nominal torque [N·m], max elastic energy [J].
STIFFNESS_RANGE = (0.070 / _DEG, 2.200 / _DEG)
NOMINAL_TORQUE = 8.5
MAX_ELASTIC_ENERGY = 0.86
_SPRING = 81.7e3  # [N/m] the DSO-VSA's springs
_SLOWER = 55.7 / NOMINAL_TORQUE  # gear ratio scale: the same motors give 8.5 N·m


@dataclass(frozen=True)
class HVSAParams(DSOVSAParams):
    """The HVSA of Table II as a lever on the DSO-VSA's pivot mechanism (SI units).

    Inherits the DTM and pivot geometry (ring, sun, R0, l_t) of :class:`DSOVSAParams`;
    ``output_radius`` is unused (the lever's arm replaces it).

    Attributes:
        ratio_ring, ratio_sun: The DSO-VSA's -100 and 50 divided by 55.7/8.5 = 6.55: the same
            motors' continuous torque gives the nominal 8.5 N·m, and the pivot may turn at up to
            29.5 rad/s (M2's 2150 rpm through 7.63), fast enough for the 0.16 s stiffness
            variation time.
        spring_constant: K [N/m]: the DSO-VSA's 81.7 N/mm (only the lever differs).
        spring_max_compression: Spring travel h [m]: ``sqrt(2 * 0.86 J / K)`` = 4.59 mm, the
            Table II max elastic energy.
        max_deflection_mech: Deflection stop [rad]: Table II's ±30 deg.
        nominal_torque: [N·m]: Table II's 8.5 N·m.
        nominal_speed: [rad/s]: 43 rpm x 6.55 (the motors' rated speeds through the ratios).
        stiffness_variation_time: [s]: Table II's 0.16 s.
        arm_min: Effective arm at l_s = 0 [m]: ``sqrt(0.070 N·m/deg / K)`` = 7.01 mm.
        arm_max: Effective arm at l_s = l_t [m]: ``sqrt(2.200 N·m/deg / K)`` = 39.28 mm.
    """

    ratio_ring: float = -100.0 / _SLOWER
    ratio_sun: float = 50.0 / _SLOWER
    spring_constant: float = _SPRING
    spring_max_compression: float = math.sqrt(2.0 * MAX_ELASTIC_ENERGY / _SPRING)
    max_deflection_mech: float = math.radians(30.0)
    nominal_torque: float = NOMINAL_TORQUE
    nominal_speed: float = 43.0 * 2.0 * math.pi / 60.0 * _SLOWER
    stiffness_variation_time: float = 0.16
    arm_min: float = math.sqrt(STIFFNESS_RANGE[0] / _SPRING)
    arm_max: float = math.sqrt(STIFFNESS_RANGE[1] / _SPRING)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.arm_max > self.arm_min:
            raise ParameterError("arm_max", self.arm_max, f"a value > arm_min = {self.arm_min} m")


def hvsa_gains() -> CascadeGains:
    """The cascade PI's gains for the HVSA: the DSO-VSA's, with the pivot loop's limits
    calibrated so that the 90 % rise of the full pivot step takes Table II's 0.16 s
    (:func:`stiffness_variation_time`): feedback rate 21.5 rad/s, acceleration 250 rad/s^2
    (1.9 N·m on the HVSA's 7.7e-3 kg·m^2 pivot inertia: with the pivot's friction it keeps M2,
    which carries the pivot while theta_pos is held, inside its continuous current), and a
    stiffer pivot P loop (60 1/s) to follow the deflection's 2 Hz stiffness demand."""
    return CascadeGains(pivot_kp=60.0, pivot_rate_limit=21.5, pivot_acceleration=250.0)


def hvsa_dynamics() -> DynamicsParams:
    """The HVSA's dynamics: the DSO-VSA's motors, inertias, contacts and losses, with its pivot
    and gear friction scaled to its size.

    * pivot_friction 0.5 N·m, pivot_viscous 0.01 N·m·s/rad: Table II's 0.16 s needs the pivot
      at ~20 rad/s, and with the DSO-VSA's 2 N·m + 0.05 N·m·s/rad the pivot alone would take
      3.1 N·m at that rate, more than M2 can give it (1.5 x 2.83 N·m while theta_pos is held):
      the HVSA's figure implies a lighter-running pivot drive (rolling carriage, ~0.1 x the
      spring preload K h = 375 N at a ~13 mm lever is 0.5 N·m).
    * ring/sun gear friction: the DSO-VSA's 1 % rule at the HVSA's train torques (5.67 N·m,
      2.83 N·m) and its 6.55x higher speeds: 0.057 N·m + 0.002 N·m·s/rad, 0.028 N·m +
      0.001 N·m·s/rad.
    """
    return DynamicsParams(
        pivot_friction=0.5,
        pivot_viscous=0.01,
        ring_coulomb=0.057,
        ring_viscous=0.002,
        sun_coulomb=0.028,
        sun_viscous=0.001,
    )


def _hvsa(params: DSOVSAParams | None) -> HVSAParams:
    """``params`` if it is an :class:`HVSAParams` (default one if None).

    Raises:
        ParameterError: If it is another parameter set (it has no lever arms).
    """
    if params is None:
        return HVSAParams()
    if not isinstance(params, HVSAParams):
        raise ParameterError("params", type(params).__name__, "an HVSAParams (the lever's arms)")
    return params


class CoupledVSA(DSOVSA):
    """The HVSA plant (same state layout and API as :class:`DSOVSA`); its spring is the
    kernels' ``LAW_COUPLED`` (:func:`exo_vsa.actuator.kernels.spring`).

    Args:
        params: Default :class:`HVSAParams`.
        dynamics: Default :func:`hvsa_dynamics`.
        state: As :class:`DSOVSA`.
    """

    law = LAW_COUPLED

    def __init__(
        self,
        params: DSOVSAParams | None = None,
        dynamics: DynamicsParams | None = None,
        state: list[float] | None = None,
    ) -> None:
        super().__init__(_hvsa(params), dynamics or hvsa_dynamics(), state)

    def local_stiffness(self, state: list[float], q_out: float) -> float:
        """Stiffness ``k(l_s) cos(2 phi)`` felt at the current deflection [N·m/rad]."""
        return self.stiffness(state) * math.cos(2.0 * (q_out - state[0]))


class CoupledCascadePI(CascadePI):
    """The same cascade PI, with the set points of the HVSA's law (``LAW_COUPLED``).

    The pivot set point makes the local stiffness ``k(l_s) cos(2 phi_meas)`` equal the
    desired one; the deflection set point inverts ``torque = -k sin(2 phi) / 2``.

    Args:
        params: Default :class:`HVSAParams`.
        dynamics: Default :func:`hvsa_dynamics`.
        gains: Default :func:`hvsa_gains`.
    """

    law = LAW_COUPLED

    def __init__(
        self,
        params: DSOVSAParams | None = None,
        dynamics: DynamicsParams | None = None,
        gains: CascadeGains | None = None,
    ) -> None:
        super().__init__(_hvsa(params), dynamics or hvsa_dynamics(), gains or hvsa_gains())


def record(params: HVSAParams | None = None, dynamics: DynamicsParams | None = None) -> Any:
    """The HVSA's :data:`~exo_vsa.actuator.records.ACTUATOR` record (``LAW_COUPLED``)."""
    return pack_actuator(
        params or HVSAParams(), dynamics or hvsa_dynamics(), hvsa_gains(), LAW_COUPLED
    )


def stiffness_at(pivot: float, params: HVSAParams | None = None) -> float:
    """The HVSA's zero-deflection stiffness ``K r(l_s)^2`` [N·m/rad] at a pivot [m] in
    [0, l_t] (structure in series excluded)."""
    p = params or HVSAParams()
    if not 0.0 <= pivot <= p.stroke:
        raise ParameterError("pivot", pivot, f"a value in [0, {p.stroke!r}] m")
    return float(laws.hvsa_stiffness(record(p), pivot))


def stiffness_variation_time(params: HVSAParams | None = None) -> float:
    """Simulated stiffness variation time [s]: the 90 % rise time of the HVSA's full pivot
    step (0 -> l_t, the softest to the stiffest setting) under its cascade PI, output held
    (Table II: 0.16 s)."""
    from exo_vsa.experiments.harness import run
    from exo_vsa.experiments.paper import crossing_time

    p = params or HVSAParams()
    plant = CoupledVSA(p)
    top = plant.stiffness([0.0, math.pi, 0.0, 0.0])
    start = 0.05
    trace = run(plant, CoupledCascadePI(p), lambda t: (top if t >= start else 0.0, 0.0, 0.0), 0.4)
    return crossing_time(trace.time, trace.pivot, start, 0.9 * p.stroke)


def datasheet(params: HVSAParams | None = None, simulate: bool = True) -> dict[str, Any]:
    """The HVSA's Table II row from its parameters (paper units, labelled keys): stiffness
    range [N·m/deg], deflection range [deg] (the stop, where the spring's travel allows it),
    nominal torque [N·m], max elastic energy [J], and (``simulate``) the simulated stiffness
    variation time [s]."""
    p = params or HVSAParams()
    a = record(p)
    sheet: dict[str, Any] = {
        "stiffness_min_Nm_per_deg": to_nm_per_deg(float(laws.hvsa_stiffness(a, 0.0))),
        "stiffness_max_Nm_per_deg": to_nm_per_deg(float(laws.hvsa_stiffness(a, p.stroke))),
        "deflection_range_deg": math.degrees(float(laws.spring_travel(a, 0.0))),
        "nominal_torque_Nm": p.nominal_torque,
        "max_elastic_energy_J": 0.5 * p.spring_constant * p.spring_max_compression**2,
        "decoupled": False,
    }
    if simulate:
        sheet["stiffness_variation_time_s"] = stiffness_variation_time(p)
    return sheet


__all__ = [
    "CoupledCascadePI",
    "CoupledVSA",
    "HVSAParams",
    "datasheet",
    "hvsa_dynamics",
    "hvsa_gains",
    "record",
    "stiffness_at",
    "stiffness_variation_time",
]
