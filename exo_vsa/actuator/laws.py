r"""The static laws of the DSO-VSA, each written once as a compiled scalar function.

Every other place calls these: the vectorised API (:mod:`exo_vsa.actuator.vsm`), the actuator
dynamics and the cascade PI (:mod:`exo_vsa.actuator.kernels`), the simulator's bank and the
allocator (:mod:`exo_vsa.allocation`). Each function takes an
:data:`~exo_vsa.actuator.records.ACTUATOR` record ``a`` (fields by name) and floats; SI units:
pivot ``lever`` l_s [m], angles [rad], stiffness [N·m/rad], compliance [rad/(N·m)], torque
[N·m]. Reference: ``shared/reference/dso-vsa-model.md`` section 3 and section 8.

- Pivot law (Cardan pair): :math:`l_s = R_0 (1 - \cos\theta_{pivot})` and its inverse.
- Stiffness law: :math:`\delta = r_\tau^2 k_s \left(\frac{l_s}{l_t - l_s}\right)^2`, written in
  compliance :math:`c = 1/\delta = ((l_t - l_s)/l_s)^2 / (r_\tau^2 k_s)`; its inverse
  :math:`l_s = l_t / (1 + \sqrt{r_\tau^2 k_s c})` covers both ends (c = inf: pivot 0, c = 0:
  the rigid end).
- In series with the structure: :math:`k = \delta k_{struct} / (\delta + k_{struct})`
  (:mod:`exo_vsa.actuator.dynamics`), and its inverse.
- Spring travel: :math:`\theta_{\tau,max} = \min(\theta_{mech}, h_{s,max}(l_t - l_s)/(r_\tau l_s))`.
- Torque envelope: :math:`\tau_{env} = \min(\delta\,\theta_{mech},\ h_{s,max}\sqrt{k_s \delta},\
  \tau_{nom})`, which equals ``stiffness * max_deflection`` capped by the nominal torque
  (the second piece is :math:`\delta\,h_{s,max}(l_t - l_s)/(r_\tau l_s)`).
- Stiffness slope :math:`d\delta/dl_s = 2 \delta l_t / (l_s (l_t - l_s))` and that of the
  series stiffness, :math:`dk/dl_s = (k_{struct}/(\delta + k_{struct}))^2\, d\delta/dl_s`:
  the pivot back-drive (:func:`pivot_force`) is :math:`-\partial E/\partial\theta_{pivot}`
  of the spring energy.
- Backlash (Nordin & Gutman's dead zone, :func:`dead_zone`) and the drivers' current window
  with back-EMF (:func:`current_window`).

The coupled baseline (``a.law == LAW_COUPLED``, the HVSA of :mod:`exo_vsa.actuator.coupled`)
has its own stiffness law, arm :math:`r(l_s) = r_{min} + (r_{max} - r_{min}) l_s / l_t`,
:math:`k_0 = k_s r^2` at zero deflection, spring travel :math:`\arcsin(h_{s,max}/r)`: the
laws below dispatch on ``a.law`` where the two designs differ.
"""

from __future__ import annotations

import math

from exo_vsa._numba import njit
from exo_vsa.actuator.records import LAW_COUPLED

_PI = math.pi
_INF = math.inf


@njit(cache=True)
def pivot_of_angle(a, theta_pivot: float) -> float:  # noqa: ANN001
    """Pivot l_s [m] of the pivot gear angle [rad] (clamped to its travel [0, pi])."""
    angle = 0.0 if theta_pivot < 0.0 else (_PI if theta_pivot > _PI else theta_pivot)
    return a.gear_radius * (1.0 - math.cos(angle))


@njit(cache=True)
def angle_of_pivot(a, lever: float) -> float:  # noqa: ANN001
    """Pivot gear angle [rad] in [0, pi] of a pivot l_s [m] (inverse of the pivot law)."""
    cosine = 1.0 - lever / a.gear_radius
    cosine = -1.0 if cosine < -1.0 else (1.0 if cosine > 1.0 else cosine)  # rounding only
    return math.acos(cosine)


@njit(cache=True)
def compliance(a, lever: float) -> float:  # noqa: ANN001
    """Compliance 1/delta [rad/(N·m)] of the stiffness law at a pivot in [0, l_t] [m]
    (inf at 0, 0 at the rigid end)."""
    if lever <= 0.0:
        return _INF
    ratio = (a.stroke - lever) / lever
    return ratio * ratio / a.lever_gain


@njit(cache=True)
def stiffness(a, lever: float) -> float:  # noqa: ANN001
    """Stiffness law delta [N·m/rad] at a pivot in [0, l_t] [m] (0 at 0, inf at l_t); the
    HVSA's :func:`hvsa_stiffness` for ``LAW_COUPLED``."""
    if a.law == LAW_COUPLED:
        return hvsa_stiffness(a, lever)
    c = compliance(a, lever)
    return _INF if c == 0.0 else 1.0 / c


@njit(cache=True)
def pivot_for_compliance(a, value: float) -> float:  # noqa: ANN001
    """Pivot [m] of a compliance [rad/(N·m)] in [0, inf]: the inverse stiffness law."""
    return a.stroke / (1.0 + math.sqrt(a.lever_gain * value))


@njit(cache=True)
def pivot_for_stiffness(a, value: float) -> float:  # noqa: ANN001
    """Pivot [m] of a stiffness law value [N·m/rad] in [0, inf] (the HVSA's: clamped to its
    stroke's range)."""
    if a.law == LAW_COUPLED:
        return hvsa_pivot_for_stiffness(a, value)
    return pivot_for_compliance(a, _INF if value == 0.0 else 1.0 / value)


@njit(cache=True)
def in_series(law: float, structure: float) -> float:
    """Stiffness [N·m/rad] of the law in series with the structure (``inf`` law: the
    structure)."""
    if law == _INF:
        return structure
    return law * structure / (law + structure)


@njit(cache=True)
def series_stiffness(a, lever: float) -> float:  # noqa: ANN001
    """Stiffness acting on the link [N·m/rad] at a pivot [m]: the law in series with
    ``structural_stiffness``."""
    return in_series(stiffness(a, lever), a.structural_stiffness)


@njit(cache=True)
def law_for_series(a, value: float) -> float:  # noqa: ANN001
    """The stiffness law value [N·m/rad] whose series combination with the structure is
    ``value`` [N·m/rad] (inf at or above the structure's)."""
    structure = a.structural_stiffness
    if value >= structure:
        return _INF
    return value * structure / (structure - value)


@njit(cache=True)
def spring_travel(a, lever: float) -> float:  # noqa: ANN001
    """Largest deflection [rad] at a pivot [m]: the spring's travel or the mechanical stop
    (the stop at 0; 0 at the rigid end)."""
    if a.law == LAW_COUPLED:
        ratio = a.spring_compression / hvsa_arm(a, lever)
        travel = math.asin(ratio) if ratio < 1.0 else 0.5 * _PI
        return travel if travel < a.deflection_mech else a.deflection_mech
    if lever <= 0.0:
        return a.deflection_mech
    travel = a.spring_compression * (a.stroke - lever) / (a.output_radius * lever)
    return travel if travel < a.deflection_mech else a.deflection_mech


@njit(cache=True)
def stop_torque(a, value: float) -> float:  # noqa: ANN001
    """Torque [N·m] at the mechanical deflection stop for a stiffness-law value [N·m/rad]:
    ``delta theta_mech`` (the envelope's first piece)."""
    return value * a.deflection_mech


@njit(cache=True)
def spring_torque(a, value: float) -> float:  # noqa: ANN001
    """Torque [N·m] at the spring's full compression for a stiffness-law value [N·m/rad]:
    ``h_s,max sqrt(k_s delta)`` (the envelope's second piece)."""
    return a.spring_compression * math.sqrt(a.spring_constant * value)


@njit(cache=True)
def torque_envelope(a, value: float) -> float:  # noqa: ANN001
    """Torque magnitude [N·m] the actuator can hold at a stiffness-law value [N·m/rad]:
    ``min(delta theta_mech, h_s,max sqrt(k_s delta), nominal)`` (inf: the nominal torque)."""
    envelope = a.nominal_torque
    if value == _INF:
        return envelope
    if a.law == LAW_COUPLED:
        # tau = k0 sin(2 phi) / 2 at the HVSA's travel for the arm of this k0
        travel = spring_travel(a, hvsa_pivot_for_stiffness(a, value))
        held = 0.5 * value * math.sin(2.0 * travel)
        return held if held < envelope else envelope
    stop = stop_torque(a, value)
    spring = spring_torque(a, value)
    if stop < envelope:
        envelope = stop
    if spring < envelope:
        envelope = spring
    return envelope


@njit(cache=True)
def stiffness_for_torque(a, torque: float) -> float:  # noqa: ANN001
    """Lowest stiffness-law value [N·m/rad] whose envelope holds ``torque`` [N·m] (inverse of
    :func:`torque_envelope` below the nominal torque)."""
    stop = torque / a.deflection_mech
    spring = torque * torque / (a.spring_compression**2 * a.spring_constant)
    return stop if stop > spring else spring


@njit(cache=True)
def stiffness_slope(a, lever: float) -> float:  # noqa: ANN001
    """Slope of the stiffness law d delta / d l_s [N·m/(rad·m)] at a pivot in (0, l_t) [m]:
    ``2 delta l_t / (l_s (l_t - l_s))`` (derivative of the stiffness law, reference section
    3); 0 at the travel ends (where the series stiffness is flat or delta is 0); the HVSA's
    ``2 k_s r dr/dl_s``."""
    if a.law == LAW_COUPLED:
        return 2.0 * a.spring_constant * hvsa_arm(a, lever) * (a.arm_max - a.arm_min) / a.stroke
    if lever <= 0.0 or lever >= a.stroke:
        return 0.0
    return 2.0 * stiffness(a, lever) * a.stroke / (lever * (a.stroke - lever))


@njit(cache=True)
def series_stiffness_slope(a, lever: float) -> float:  # noqa: ANN001
    """Slope dk/dl_s [N·m/(rad·m)] of :func:`series_stiffness`: the quotient rule of
    :func:`in_series`, ``(k_struct / (delta + k_struct))^2 d delta / d l_s`` (0 at the rigid
    end, where k -> k_struct)."""
    law = stiffness(a, lever)
    if law == _INF:
        return 0.0
    share = a.structural_stiffness / (law + a.structural_stiffness)
    return share * share * stiffness_slope(a, lever)


@njit(cache=True)
def pivot_force(a, angle: float, shape: float) -> float:  # noqa: ANN001
    r"""Generalised force on theta_pivot [N·m] of the spring energy
    :math:`E = \tfrac12 k(l_s)\,g(\theta_\tau)`: :math:`-\partial E/\partial\theta_{pivot}
    = -\tfrac12\, g\, (dk/dl_s)\, R_0 \sin\theta_{pivot}` (``dl_s/dtheta`` of the pivot law).

    Args:
        a: Actuator constants.
        angle: Pivot gear angle [rad] (clamped to [0, pi] as the pivot law).
        shape: :math:`g(\theta_\tau)` [rad^2]: the (dead-zoned) deflection squared for the
            DSO-VSA's linear spring, :math:`\sin^2` of it for the HVSA's lever.
    """
    clamped = 0.0 if angle < 0.0 else (_PI if angle > _PI else angle)
    lever = a.gear_radius * (1.0 - math.cos(clamped))
    slope = series_stiffness_slope(a, lever)
    return -0.5 * shape * slope * a.gear_radius * math.sin(clamped)


@njit(cache=True)
def dead_zone(deflection: float, half_width: float) -> float:
    """Backlash as a dead zone (Nordin & Gutman 2002, "Controlling mechanical systems with
    backlash", eq. 3): the transmitted deflection [rad] of a relative displacement [rad] with
    a clearance of ``2 half_width`` [rad]: 0 inside, ``deflection -+ half_width`` outside."""
    if deflection > half_width:
        return deflection - half_width
    if deflection < -half_width:
        return deflection + half_width
    return 0.0


@njit(cache=True)
def current_window(  # noqa: ANN201
    limit: float, voltage: float, resistance: float, torque_constant: float, omega: float
):
    """``(lowest, highest)`` current [A] a driver can push at rotor rate ``omega`` [rad/s]:
    ``[(-V - k_e omega)/R, (V - k_e omega)/R]`` (supply ``voltage`` [V], winding
    ``resistance`` [Ohm], back-EMF constant k_e = ``torque_constant`` [V·s/rad] in SI)
    intersected with the continuous current ``[-limit, limit]``. ``voltage = inf``: the
    current limit only. The torque-speed line falls to zero at the no-load speed V/k_e."""
    if voltage == _INF:
        return -limit, limit
    emf = torque_constant * omega
    low = (-voltage - emf) / resistance
    high = (voltage - emf) / resistance
    low = -limit if low < -limit else low
    high = limit if high > limit else high
    if low > high:  # beyond the no-load speed: the driver can only brake
        low = high = 0.5 * (low + high)
    return low, high


@njit(cache=True)
def hvsa_arm(a, lever: float) -> float:  # noqa: ANN001
    """The HVSA's effective arm r [m] at a pivot in [0, l_t] [m]: linear in the pivot,
    ``r_min + (r_max - r_min) l_s / l_t`` (clamped to the stroke)."""
    x = 0.0 if lever < 0.0 else (a.stroke if lever > a.stroke else lever)
    return a.arm_min + (a.arm_max - a.arm_min) * x / a.stroke


@njit(cache=True)
def hvsa_stiffness(a, lever: float) -> float:  # noqa: ANN001
    """The HVSA's stiffness at zero deflection [N·m/rad]: ``k_s r(l_s)^2``."""
    arm = hvsa_arm(a, lever)
    return a.spring_constant * arm * arm


@njit(cache=True)
def hvsa_pivot_for_stiffness(a, value: float) -> float:  # noqa: ANN001
    """Pivot [m] of the HVSA's zero-deflection stiffness [N·m/rad] (inverse of
    :func:`hvsa_stiffness`), clamped to [0, l_t] (its range is finite at both ends)."""
    arm = math.sqrt(value / a.spring_constant) if value < _INF else a.arm_max
    lever = a.stroke * (arm - a.arm_min) / (a.arm_max - a.arm_min)
    return 0.0 if lever < 0.0 else (a.stroke if lever > a.stroke else lever)


__all__ = [
    "angle_of_pivot",
    "compliance",
    "current_window",
    "dead_zone",
    "hvsa_arm",
    "hvsa_pivot_for_stiffness",
    "hvsa_stiffness",
    "in_series",
    "law_for_series",
    "pivot_for_compliance",
    "pivot_for_stiffness",
    "pivot_force",
    "pivot_of_angle",
    "series_stiffness",
    "series_stiffness_slope",
    "spring_torque",
    "spring_travel",
    "stiffness",
    "stiffness_for_torque",
    "stiffness_slope",
    "stop_torque",
    "torque_envelope",
]
