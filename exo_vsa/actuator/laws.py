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
"""

from __future__ import annotations

import math

from exo_vsa._numba import njit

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
    """Stiffness law delta [N·m/rad] at a pivot in [0, l_t] [m] (0 at 0, inf at l_t)."""
    c = compliance(a, lever)
    return _INF if c == 0.0 else 1.0 / c


@njit(cache=True)
def pivot_for_compliance(a, value: float) -> float:  # noqa: ANN001
    """Pivot [m] of a compliance [rad/(N·m)] in [0, inf]: the inverse stiffness law."""
    return a.stroke / (1.0 + math.sqrt(a.lever_gain * value))


@njit(cache=True)
def pivot_for_stiffness(a, value: float) -> float:  # noqa: ANN001
    """Pivot [m] of a stiffness law value [N·m/rad] in [0, inf]."""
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


__all__ = [
    "angle_of_pivot",
    "compliance",
    "in_series",
    "law_for_series",
    "pivot_for_compliance",
    "pivot_for_stiffness",
    "pivot_of_angle",
    "series_stiffness",
    "spring_torque",
    "spring_travel",
    "stiffness",
    "stiffness_for_torque",
    "stop_torque",
    "torque_envelope",
]
