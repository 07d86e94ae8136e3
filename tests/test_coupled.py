"""Tests of exo_vsa.actuator.coupled: the HVSA baseline, its law, its Table II row."""

import math
from dataclasses import replace

import pytest

from exo_vsa.actuator import CascadePI, kernels, laws
from exo_vsa.actuator.coupled import (
    CoupledCascadePI,
    CoupledVSA,
    HVSAParams,
    datasheet,
    hvsa_dynamics,
    stiffness_at,
    stiffness_variation_time,
)
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.exceptions import ParameterError

P = HVSAParams()
IDEAL = hvsa_dynamics().without_losses()


def state_at(pivot, rate_pivot=0.0):
    return [0.0, math.acos(1.0 - pivot / P.internal_gear_radius), 0.0, rate_pivot]


def test_parameters_reproduce_the_table_ii_row():
    """0.070-2.200 N·m/deg, ±30 deg, 8.5 N·m, 0.86 J, not decoupled (Table II, HVSA)."""
    row = datasheet(simulate=False)
    assert row["stiffness_min_Nm_per_deg"] == pytest.approx(0.070, rel=1e-9)
    assert row["stiffness_max_Nm_per_deg"] == pytest.approx(2.200, rel=1e-9)
    assert row["deflection_range_deg"] == pytest.approx(30.0)
    assert row["nominal_torque_Nm"] == 8.5
    assert row["max_elastic_energy_J"] == pytest.approx(0.86)
    assert row["decoupled"] is False
    # the same motors' continuous torque through its ratios is the nominal torque
    m1 = hvsa_dynamics().motor_1
    assert abs(P.ratio_ring) * m1.continuous_torque / P.alpha == pytest.approx(8.5)


def test_stiffness_variation_time_is_table_ii():
    """The full pivot step's 90 % rise time under its cascade PI is 0.16 s within 3 %."""
    assert stiffness_variation_time() == pytest.approx(0.16, rel=0.03)


def test_zero_deflection_stiffness_is_k_r_squared():
    """The spring's slope at zero deflection (finite difference) is K r(l_s)^2 in series
    with the structure, the arm linear in the pivot."""
    act = CoupledVSA(dynamics=IDEAL)
    for pivot in (0.0, 0.020, 0.043, 0.060):
        s = state_at(pivot)
        h = 1e-6
        slope = -(act.spring_torque(s, h, 0.0) - act.spring_torque(s, -h, 0.0)) / (2 * h)
        arm = P.arm_min + (P.arm_max - P.arm_min) * pivot / P.stroke
        law = P.spring_constant * arm**2
        assert law == pytest.approx(stiffness_at(pivot))
        k_struct = IDEAL.structural_stiffness
        assert slope == pytest.approx(law * k_struct / (law + k_struct), rel=1e-6)


def test_stiffness_depends_on_deflection():
    """Local stiffness k cos(2 phi): finite difference of the torque at phi = 0.15 rad."""
    act = CoupledVSA(dynamics=IDEAL)
    s = state_at(0.040)
    phi, h = 0.15, 1e-6
    slope = -(act.spring_torque(s, phi + h, 0.0) - act.spring_torque(s, phi - h, 0.0)) / (2 * h)
    assert slope == pytest.approx(act.local_stiffness(s, phi), rel=1e-5)
    assert slope < act.stiffness(s) * 0.96


def test_load_back_drives_the_pivot():
    """Deflected at rest with no current, the pivot feels -dE/dtheta_pivot of
    E = k(l_s) sin^2(phi) / 2 (finite difference), toward soft."""
    act = CoupledVSA(dynamics=IDEAL)
    s, phi = state_at(0.040), 0.15
    state_dot, _, _ = act.derivative(s, 0.0, 0.0, phi, 0.0)
    (_, b), (_, c) = act.mass_matrix
    force = b * state_dot[2] + c * state_dot[3]
    h = 1e-7
    lo, hi = list(s), list(s)
    lo[1] -= h
    hi[1] += h
    gradient = 0.5 * (act.stiffness(hi) - act.stiffness(lo)) / (2 * h) * math.sin(phi) ** 2
    assert force == pytest.approx(-gradient, rel=1e-5)
    assert force < 0.0


def test_energy_conserved_with_the_pivot_moving():
    """Lossless, zero currents, output held: kinetic + k(l_s) sin^2(phi) / 2 is conserved
    while the deflection oscillates and the pivot travels."""
    lossless = replace(
        IDEAL,
        motor_1=replace(IDEAL.motor_1, viscous_friction=0.0, coulomb_friction=0.0),
        motor_2=replace(IDEAL.motor_2, viscous_friction=0.0, coulomb_friction=0.0),
        deflection_damping=0.0,
        damping_time=0.0,
        pivot_friction=0.0,
        pivot_viscous=0.0,
    )
    act = CoupledVSA(dynamics=lossless, state=state_at(0.030, -3.0))
    q_out = 0.15  # inside the spring's travel (the hard stop's energy is not counted)
    (a, b), (_, c) = act.mass_matrix

    def energy():
        s = act.state
        kinetic = 0.5 * (a * s[2] ** 2 + 2 * b * s[2] * s[3] + c * s[3] ** 2)
        return kinetic + 0.5 * act.stiffness(s) * math.sin(q_out - s[0]) ** 2

    start, pivots = energy(), []
    for _ in range(100):
        act.step(1e-3, 0.0, 0.0, q_out)
        pivots.append(act.pivot(act.state))
        assert energy() == pytest.approx(start, rel=1e-6)
        assert not act.in_contact(act.state, q_out)
    assert max(pivots) - min(pivots) > 0.003


def test_controller_moves_pivot_with_deflection():
    """To hold a stiffness the coupled controller asks for a stiffer pivot when deflected."""
    constants = CoupledCascadePI().constants
    straight = kernels.pivot_target(constants, 50.0, 0.0)
    deflected = kernels.pivot_target(constants, 50.0, 0.2)
    assert deflected > straight
    assert kernels.deflection_target(constants, -1.0, 100.0) == pytest.approx(0.5 * math.asin(0.02))
    # the DSO-VSA's set point does not depend on the deflection
    dso = CascadePI().constants
    assert kernels.pivot_target(dso, 100.0, 0.2) == kernels.pivot_target(dso, 100.0, 0.0)


def test_envelope_is_the_spring_travel_or_the_nominal_torque():
    """Torque envelope min(k0 sin(2 phi_max) / 2, 8.5 N·m), phi_max = min(30 deg,
    asin(h / r)): the stop binds at the soft end, the spring's travel above r = 2 h."""
    a = CoupledCascadePI().constants
    soft = stiffness_at(0.0)
    assert laws.torque_envelope(a, soft) == pytest.approx(0.5 * soft * math.sin(math.radians(60)))
    pivot = 0.020
    arm = P.arm_min + (P.arm_max - P.arm_min) * pivot / P.stroke
    travel = math.asin(P.spring_max_compression / arm)
    assert travel < math.radians(30.0)
    k0 = stiffness_at(pivot)
    assert laws.torque_envelope(a, k0) == pytest.approx(0.5 * k0 * math.sin(2 * travel))
    assert laws.torque_envelope(a, stiffness_at(P.stroke)) == 8.5


def test_bad_parameters_are_rejected():
    """An arm range that does not grow is a ParameterError naming the field."""
    with pytest.raises(ParameterError, match="arm_max"):
        HVSAParams(arm_max=0.005)
    with pytest.raises(ParameterError, match="pivot"):
        stiffness_at(0.1)
    with pytest.raises(ParameterError, match="HVSAParams"):
        CoupledVSA(DSOVSAParams())


@pytest.mark.slow
def test_hvsa_pivot_moves_far_more_than_the_dso_vsa_s():
    """Decoupling experiment (same stiffness, 7 N·m at 1 Hz): the HVSA's pivot moves to hold
    the stiffness (> 0.1 mm std, > 50x the DSO-VSA's); its torque ripple is larger."""
    from exo_vsa.experiments import paper

    metrics = paper.decoupling(duration=2.0)[0]["decoupling"]
    hvsa, dso = metrics["coupled"], metrics["dso_vsa"]
    assert hvsa["pivot_std_mm"] > 0.1
    assert hvsa["pivot_std_mm"] > 50.0 * dso["pivot_std_mm"]
    assert hvsa["torque_rms_error_Nm"] > dso["torque_rms_error_Nm"]
