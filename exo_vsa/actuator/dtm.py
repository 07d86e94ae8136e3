"""Differential transmission mechanism (DTM) of the DSO-VSA: a planetary set, pure functions.

Motor M1 drives the ring gear through ``n1 = ratio_ring`` (negative: an external gear meshes the
ring's outer teeth), motor M2 drives the sun through ``n2 = ratio_sun``. The planet carrier turns
the VSM internal gear (``theta_pos``); the carrier relative to the sun is the pivot gear's
revolution (``theta_pivot``). Angles [rad], rates [rad/s], torques [N·m].
Reference: ``shared/reference/dso-vsa-model.md`` section 2 (eq. 14 of the paper).

Erratum handled here: the paper's velocity allocation (its eqs. 22-23) swaps the pivot terms.
:func:`inputs` is derived from the forward kinematics :func:`outputs`, and the velocity
allocation :func:`motor_rates` uses it, so a pure pivot change leaves ``theta_pos`` still.
"""

from __future__ import annotations

from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.validation import ArrayLike


def outputs(params: DSOVSAParams, theta_ring: ArrayLike, theta_sun: ArrayLike) -> tuple:
    r"""Forward kinematics: ring and sun angles [rad] -> ``(theta_pos, theta_pivot)`` [rad].

    :math:`\theta_{pos} = \alpha\theta_r + (1-\alpha)\theta_s`,
    :math:`\theta_{pivot} = \alpha(\theta_r - \theta_s)`, :math:`\alpha = R/(R+r)`.
    """
    alpha = params.alpha
    return (
        alpha * theta_ring + (1.0 - alpha) * theta_sun,
        alpha * (theta_ring - theta_sun),
    )


def inputs(params: DSOVSAParams, theta_pos: ArrayLike, theta_pivot: ArrayLike) -> tuple:
    r"""Inverse kinematics: ``(theta_pos, theta_pivot)`` [rad] -> ``(theta_ring, theta_sun)``.

    :math:`\theta_r = \theta_{pos} + (r/R)\theta_{pivot}`,
    :math:`\theta_s = \theta_{pos} - \theta_{pivot}`. Linear, so it maps rates too.
    """
    ratio = params.sun_radius / params.ring_radius
    return theta_pos + ratio * theta_pivot, theta_pos - theta_pivot


def torque_split(params: DSOVSAParams, output_torque: ArrayLike) -> tuple:
    r"""Ring and sun drive torques [N·m] that deliver ``output_torque`` at the carrier.

    With no load on the pivot (the spring force is normal to its travel) virtual work gives
    :math:`\tau_r = \alpha\tau_c` and :math:`\tau_s = (1-\alpha)\tau_c`: the ring carries 2/3 and
    the sun 1/3 of the output torque (a 2:1 ring:sun share for R = 2r). These are the torques the
    gears apply to the train; the reaction torques of the paper's statics,
    :math:`\tau_r:\tau_s:\tau_c = -R:-r:(R+r)`, are their negatives.
    """
    alpha = params.alpha
    return alpha * output_torque, (1.0 - alpha) * output_torque


def generalized_torques(
    params: DSOVSAParams, ring_torque: ArrayLike, sun_torque: ArrayLike
) -> tuple:
    r"""Ring and sun torques [N·m] -> generalised torques ``(on theta_pos, on theta_pivot)``.

    Transpose of the inverse kinematics Jacobian (virtual work):
    :math:`\tau_{pos} = \tau_r + \tau_s`, :math:`\tau_{pivot} = (r/R)\tau_r - \tau_s`.
    """
    ratio = params.sun_radius / params.ring_radius
    return ring_torque + sun_torque, ratio * ring_torque - sun_torque


def gear_angles(params: DSOVSAParams, phi_1: ArrayLike, phi_2: ArrayLike) -> tuple:
    """Motor rotor angles [rad] -> ``(theta_ring, theta_sun)`` [rad]: ``phi_1/n1, phi_2/n2``."""
    return phi_1 / params.ratio_ring, phi_2 / params.ratio_sun


def motor_angles(params: DSOVSAParams, theta_ring: ArrayLike, theta_sun: ArrayLike) -> tuple:
    """Ring and sun angles [rad] -> motor rotor angles ``(phi_1, phi_2)`` [rad]."""
    return params.ratio_ring * theta_ring, params.ratio_sun * theta_sun


def motor_torques(params: DSOVSAParams, ring_torque: ArrayLike, sun_torque: ArrayLike) -> tuple:
    """Ring and sun drive torques [N·m] -> motor shaft torques [N·m] (ideal gears): ``tau/n``.

    At the nominal 55.7 N·m output the two motor torques have equal magnitude (about 0.37 N·m):
    the 2:1 share is a gear-torque ratio, not a motor ratio.
    """
    return ring_torque / params.ratio_ring, sun_torque / params.ratio_sun


def motor_rates(params: DSOVSAParams, pos_rate: ArrayLike, pivot_rate: ArrayLike) -> tuple:
    """Velocity allocation: internal-gear and pivot-gear rates [rad/s] -> motor rates [rad/s].

    Derived from :func:`inputs` (not the paper's eqs. 22-23, which swap the pivot terms):
    ``omega_M1 = n1 (pos_rate + (r/R) pivot_rate)``, ``omega_M2 = n2 (pos_rate - pivot_rate)``.
    """
    ring_rate, sun_rate = inputs(params, pos_rate, pivot_rate)
    return motor_angles(params, ring_rate, sun_rate)
