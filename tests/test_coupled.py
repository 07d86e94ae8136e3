"""Tests of exo_vsa.actuator.coupled: the AwAS-II-like baseline and its controller."""

import math

import pytest

from exo_vsa.actuator import CascadePI, kernels
from exo_vsa.actuator.coupled import CoupledCascadePI, CoupledVSA
from exo_vsa.actuator.dynamics import DSOVSA
from exo_vsa.actuator.params import DSOVSAParams

P = DSOVSAParams()


def state_at(pivot):
    return [0.0, math.acos(1.0 - pivot / P.internal_gear_radius), 0.0, 0.0]


def test_matches_dso_vsa_at_zero_deflection():
    """Same stiffness as the DSO-VSA at zero deflection (finite difference)."""
    s = state_at(0.040)
    h = 1e-6
    coupled = -(CoupledVSA().spring_torque(s, h, 0.0) - CoupledVSA().spring_torque(s, -h, 0.0))
    dso = -(DSOVSA().spring_torque(s, h, 0.0) - DSOVSA().spring_torque(s, -h, 0.0))
    assert coupled / (2 * h) == pytest.approx(dso / (2 * h), rel=1e-6)


def test_stiffness_depends_on_deflection():
    """Local stiffness k cos(2 phi): finite difference of the torque at phi = 0.15 rad."""
    act = CoupledVSA()
    s = state_at(0.040)
    phi, h = 0.15, 1e-6
    slope = -(act.spring_torque(s, phi + h, 0.0) - act.spring_torque(s, phi - h, 0.0)) / (2 * h)
    assert slope == pytest.approx(act.local_stiffness(s, phi), rel=1e-5)
    assert slope < act.stiffness(s) * 0.96


def test_load_back_drives_the_pivot():
    """Deflected at rest with no current, the coupled pivot feels -dE/dtheta_pivot; the
    DSO-VSA's does not."""
    for cls, loaded in ((CoupledVSA, True), (DSOVSA, False)):
        act = cls()
        s = state_at(0.040)
        state_dot, _, _ = act.derivative(s, 0.0, 0.0, 0.15, 0.0)
        (_, b), (_, c) = act.mass_matrix
        force = b * state_dot[2] + c * state_dot[3]
        assert bool(abs(force) > 1e-3) is loaded
        if loaded:
            # energy gradient by finite difference
            h = 1e-7
            lo, hi = list(s), list(s)
            lo[1] -= h
            hi[1] += h

            gradient = (act.stiffness(hi) - act.stiffness(lo)) / (2 * h)
            expected = -0.5 * gradient * math.sin(0.15) ** 2
            assert force == pytest.approx(expected, rel=1e-4)


def test_controller_moves_pivot_with_deflection():
    """To hold a stiffness the coupled controller asks for a stiffer pivot when deflected."""
    constants = CoupledCascadePI().constants
    straight = kernels.pivot_target(constants, 100.0, 0.0)
    deflected = kernels.pivot_target(constants, 100.0, 0.2)
    assert deflected > straight
    assert kernels.deflection_target(constants, -1.0, 100.0) == pytest.approx(0.5 * math.asin(0.02))
    # the DSO-VSA's set point does not depend on the deflection
    dso = CascadePI().constants
    assert kernels.pivot_target(dso, 100.0, 0.2) == kernels.pivot_target(dso, 100.0, 0.0)
