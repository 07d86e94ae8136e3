"""Named records the compiled actuator kernels read: one dtype each, one ``pack`` function.

- :data:`ACTUATOR` (constants of one actuator and its cascade PI, SI units): built from the
  frozen :class:`~exo_vsa.actuator.DSOVSAParams`, :class:`~exo_vsa.actuator.DynamicsParams` and
  :class:`~exo_vsa.actuator.CascadeGains` by :func:`pack_actuator`, the only function that maps
  dataclass fields to record fields.
- :data:`CONTROLLER_STATE` (the cascade PI's integrators, estimates and last command) and
  :data:`PLANT_STATE` (``theta_pos, theta_pivot, rate_pos, rate_pivot``): zero-initialised by
  :func:`~exo_vsa._numba.records`.

A bank of n actuators is n records of each (:mod:`exo_vsa.sim.bank`); a single
:class:`~exo_vsa.actuator.CascadePI` or :class:`~exo_vsa.actuator.DSOVSA` holds one. Kernels read
``a.lever_gain``, ``s.int_pivot``: a field has one name everywhere.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from exo_vsa._numba import field_names, record_dtype, records

if TYPE_CHECKING:
    from exo_vsa.actuator.controller import CascadeGains
    from exo_vsa.actuator.dynamics import DynamicsParams
    from exo_vsa.actuator.params import DSOVSAParams

#: Spring laws (``ACTUATOR.law``): the DSO-VSA (stiffness independent of the deflection) and
#: the coupled baseline of :mod:`exo_vsa.actuator.coupled`.
LAW_DSO = 0
LAW_COUPLED = 1

_F = "f8"

ACTUATOR = record_dtype(
    [
        # geometry and ratings (DSOVSAParams)
        ("ratio_ring", _F),  # n1 [-]
        ("ratio_sun", _F),  # n2 [-]
        ("rho", _F),  # r / R [-]
        ("alpha", _F),  # R / (R + r) [-]
        ("gear_radius", _F),  # R0 [m]
        ("stroke", _F),  # l_t [m]
        ("lever_gain", _F),  # r_tau^2 k_s [N·m/rad]
        ("spring_constant", _F),  # k_s [N/m]
        ("spring_compression", _F),  # h_s,max [m]
        ("output_radius", _F),  # r_tau [m]
        ("deflection_mech", _F),  # theta_mech [rad]
        ("nominal_torque", _F),  # [N·m]
        ("arm_min", _F),  # HVSA arm at l_s = 0 [m] (0: the DSO-VSA)
        ("arm_max", _F),  # HVSA arm at l_s = l_t [m]
        # dynamics (DynamicsParams)
        ("structural_stiffness", _F),  # k_struct [N·m/rad]
        ("m1_current_limit", _F),  # [A]
        ("m1_torque_constant", _F),  # [N·m/A]
        ("m1_viscous", _F),  # [N·m·s/rad]
        ("m1_coulomb", _F),  # [N·m]
        ("m1_friction_speed", _F),  # [rad/s]
        ("m1_voltage", _F),  # driver supply [V] (inf: no voltage limit)
        ("m1_resistance", _F),  # winding resistance [Ohm]
        ("m2_current_limit", _F),
        ("m2_torque_constant", _F),
        ("m2_voltage", _F),
        ("m2_resistance", _F),
        ("m2_viscous", _F),
        ("m2_coulomb", _F),
        ("m2_friction_speed", _F),
        ("gear_efficiency", _F),  # power transmission ratio of each gear train [-]
        ("ring_viscous", _F),  # gear friction at the ring [N·m·s/rad]
        ("ring_coulomb", _F),  # [N·m]
        ("sun_viscous", _F),  # gear friction at the sun [N·m·s/rad]
        ("sun_coulomb", _F),  # [N·m]
        ("backlash_half", _F),  # half the clearance of the deflection path [rad]
        ("damping_time", _F),  # [s]
        ("deflection_damping", _F),  # [N·m·s/rad]
        ("stop_stiffness", _F),  # [N·m/rad]
        ("stop_damping", _F),  # [N·m·s/rad]
        ("pivot_viscous", _F),  # [N·m·s/rad]
        ("pivot_friction", _F),  # [N·m]
        ("friction_speed", _F),  # [rad/s]
        ("travel_stiffness", _F),  # [N·m/rad]
        ("travel_damping", _F),  # [N·m·s/rad]
        ("inv_pp", _F),  # inverse mass matrix of (theta_pos, theta_pivot) [1/(kg·m^2)]
        ("inv_pv", _F),
        ("inv_vv", _F),
        # cascade PI (CascadeGains)
        ("dt", _F),  # control period [s]
        ("rate_blend", _F),  # dt / (dt + rate_filter) [-]
        ("pivot_kp", _F),  # [1/s]
        ("pivot_ki", _F),  # [1/s^2]
        ("pivot_feedforward", _F),  # weight of the set point's rate [-] (0: off)
        ("feedforward_blend", _F),  # dt / (dt + feedforward_filter) [-]
        ("pivot_rate_limit", _F),  # [rad/s]
        ("pivot_slew", _F),  # pivot rate reference slew per tick [rad/s]
        ("pivot_braking", _F),  # 2 * pivot_acceleration [rad/s^2]
        ("min_stiffness", _F),  # [N·m/rad]
        ("envelope_margin", _F),  # [-]
        ("backlash_compensation", _F),  # weight of the backlash inverse [-]
        ("deflection_kp", _F),  # [1/s]
        ("deflection_ki", _F),  # [1/s^2]
        ("braking", _F),  # 2 * position_deceleration [rad/s^2]
        ("velocity_ti", _F),  # [s]
        ("kv_1", _F),  # inner loop gains [A·s/rad]
        ("kv_2", _F),
        ("max_speed_1", _F),  # motor speed limits [rad/s]
        ("max_speed_2", _F),
        ("law", "i8"),  # LAW_*
    ]
)

CONTROLLER_STATE = record_dtype(
    [
        ("int_pivot", _F),  # pivot loop integrator [rad/s]
        ("int_pos", _F),  # deflection / position loop integrator [rad/s]
        ("rate_pivot_prev", _F),  # last pivot rate reference [rad/s]
        ("pivot_set_prev", _F),  # last pivot set point [rad] (reference-rate feed-forward)
        ("has_pivot_set", _F),  # 1 once a pivot set point was seen
        ("pivot_set_rate", _F),  # its filtered rate [rad/s] (the feed-forward)
        ("int_v_1", _F),  # inner velocity loop integrators [A]
        ("int_v_2", _F),
        ("prev_phi_1", _F),  # last encoder readings [rad]
        ("prev_phi_2", _F),
        ("has_prev", _F),  # 1 once an encoder reading was seen
        ("omega_1", _F),  # filtered motor rate estimates [rad/s]
        ("omega_2", _F),
        ("last_stiffness", _F),  # last valid command [N·m/rad]
        ("last_torque", _F),  # [N·m]
        ("last_equilibrium", _F),  # [rad]
        ("last_impedance", _F),  # 1: impedance mode
        ("rate_pos_ref", _F),  # last references after the speed saturation [rad/s]
        ("rate_pivot_ref", _F),
        ("w1_ref", _F),
        ("w2_ref", _F),
        ("status_flags", "i8"),  # last tick's FLAG_* bits (not "flags": numpy records have one)
    ]
)

PLANT_STATE = record_dtype(
    [
        ("theta_pos", _F),  # internal gear angle [rad]
        ("theta_pivot", _F),  # pivot gear angle [rad]
        ("rate_pos", _F),  # [rad/s]
        ("rate_pivot", _F),  # [rad/s]
    ]
)


def inverse_mass(params: DSOVSAParams, dynamics: DynamicsParams) -> tuple[float, float, float]:
    """Entries (pos-pos, pos-pivot, pivot-pivot) of the inverse mass matrix of
    ``(theta_pos, theta_pivot)`` [1/(kg·m^2)] (:mod:`exo_vsa.actuator.dynamics`)."""
    (a, b), (_, c) = mass_matrix(params, dynamics)
    det = a * c - b * b
    return c / det, -b / det, a / det


def mass_matrix(
    params: DSOVSAParams, dynamics: DynamicsParams
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Mass matrix of ``(theta_pos, theta_pivot)`` [kg·m^2] (Lagrange, reflected rotors)."""
    p, d = params, dynamics
    rho = p.sun_radius / p.ring_radius
    j1 = d.motor_1.rotor_inertia * p.ratio_ring**2
    j2 = d.motor_2.rotor_inertia * p.ratio_sun**2
    a = j1 + j2 + d.carrier_inertia
    b = j1 * rho - j2
    c = j1 * rho * rho + j2 + d.pivot_inertia
    return (a, b), (b, c)


def pack_actuator(
    params: DSOVSAParams,
    dynamics: DynamicsParams | None = None,
    gains: CascadeGains | None = None,
    law: int = LAW_DSO,
    out: Any = None,
) -> Any:
    """One :data:`ACTUATOR` record from the frozen parameters (defaults where None).

    Args:
        params: Static actuator parameters.
        dynamics: Motors, inertias, friction, contacts; default ``DynamicsParams()``.
        gains: Cascade PI gains; default ``CascadeGains()``.
        law: Spring law (``LAW_*``).
        out: A record to fill (e.g. a row of a bank); default a new one-record array's record.

    Returns:
        The filled record.
    """
    from exo_vsa.actuator.controller import CascadeGains
    from exo_vsa.actuator.dynamics import DynamicsParams

    p, d = params, dynamics or DynamicsParams()
    g = gains or CascadeGains()
    m1, m2 = d.motor_1, d.motor_2
    inv_pp, inv_pv, inv_vv = inverse_mass(p, d)
    dt = 1.0 / g.rate
    values = {
        "ratio_ring": p.ratio_ring,
        "ratio_sun": p.ratio_sun,
        "rho": p.sun_radius / p.ring_radius,
        "alpha": p.alpha,
        "gear_radius": p.internal_gear_radius,
        "stroke": p.stroke,
        "lever_gain": p.lever_gain,
        "spring_constant": p.spring_constant,
        "spring_compression": p.spring_max_compression,
        "output_radius": p.output_radius,
        "deflection_mech": p.max_deflection_mech,
        "nominal_torque": p.nominal_torque,
        "arm_min": getattr(p, "arm_min", 0.0),  # HVSAParams only
        "arm_max": getattr(p, "arm_max", 0.0),
        "structural_stiffness": d.structural_stiffness,
        "m1_current_limit": m1.continuous_current,
        "m1_torque_constant": m1.torque_constant,
        "m1_viscous": m1.viscous_friction,
        "m1_coulomb": m1.coulomb_friction,
        "m1_friction_speed": m1.friction_speed,
        "m1_voltage": m1.supply_voltage,
        "m1_resistance": m1.resistance,
        "m2_current_limit": m2.continuous_current,
        "m2_torque_constant": m2.torque_constant,
        "m2_viscous": m2.viscous_friction,
        "m2_coulomb": m2.coulomb_friction,
        "m2_friction_speed": m2.friction_speed,
        "m2_voltage": m2.supply_voltage,
        "m2_resistance": m2.resistance,
        "gear_efficiency": d.gear_efficiency,
        "ring_viscous": d.ring_viscous,
        "ring_coulomb": d.ring_coulomb,
        "sun_viscous": d.sun_viscous,
        "sun_coulomb": d.sun_coulomb,
        "backlash_half": 0.5 * d.backlash,
        "damping_time": d.damping_time,
        "deflection_damping": d.deflection_damping,
        "stop_stiffness": d.stop_stiffness,
        "stop_damping": d.stop_damping,
        "pivot_viscous": d.pivot_viscous,
        "pivot_friction": d.pivot_friction,
        "friction_speed": d.friction_speed,
        "travel_stiffness": d.travel_stiffness,
        "travel_damping": d.travel_damping,
        "inv_pp": inv_pp,
        "inv_pv": inv_pv,
        "inv_vv": inv_vv,
        "dt": dt,
        "rate_blend": dt / (dt + g.rate_filter),
        "pivot_kp": g.pivot_kp,
        "pivot_ki": g.pivot_ki,
        "pivot_feedforward": g.pivot_feedforward,
        "feedforward_blend": dt / (dt + g.feedforward_filter),
        "pivot_rate_limit": g.pivot_rate_limit,
        "pivot_slew": g.pivot_acceleration * dt,
        "pivot_braking": 2.0 * g.pivot_acceleration,
        "min_stiffness": g.min_stiffness,
        "envelope_margin": g.envelope_margin,
        "backlash_compensation": g.backlash_compensation,
        "deflection_kp": g.deflection_kp,
        "deflection_ki": g.deflection_ki,
        "braking": 2.0 * g.position_deceleration,
        "velocity_ti": g.velocity_ti,
        "kv_1": m1.rotor_inertia * g.velocity_bandwidth / m1.torque_constant,
        "kv_2": m2.rotor_inertia * g.velocity_bandwidth / m2.torque_constant,
        "max_speed_1": m1.max_speed,
        "max_speed_2": m2.max_speed,
        "law": law,
    }
    a = records(ACTUATOR)[0] if out is None else out
    for name, value in values.items():
        a[name] = value
    return a


def plant_state_of(values: Any, out: Any) -> None:
    """Write ``[theta_pos, theta_pivot, rate_pos, rate_pivot]`` into a :data:`PLANT_STATE`
    record [rad, rad, rad/s, rad/s]."""
    for name, value in zip(field_names(PLANT_STATE), values, strict=True):
        out[name] = float(value)


def plant_state_list(state: Any) -> list[float]:
    """A :data:`PLANT_STATE` record as ``[theta_pos, theta_pivot, rate_pos, rate_pivot]``."""
    return [float(state[name]) for name in field_names(PLANT_STATE)]


__all__ = [
    "ACTUATOR",
    "CONTROLLER_STATE",
    "LAW_COUPLED",
    "LAW_DSO",
    "PLANT_STATE",
    "inverse_mass",
    "mass_matrix",
    "pack_actuator",
    "plant_state_list",
    "plant_state_of",
]
