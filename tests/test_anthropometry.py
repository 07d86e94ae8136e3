"""Tests of exo_vsa.robot.anthropometry: the fitted arm against Winter's Table 4.1."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from exo_vsa.exceptions import ParameterError
from exo_vsa.robot import Anthropometry, load_exoskeleton
from exo_vsa.robot.anthropometry import WINTER_2009, elbow_gravity_torque

BODIES = [Anthropometry(), Anthropometry(1.60, 55.0), Anthropometry(1.92, 98.0)]


@pytest.mark.parametrize("body", BODIES, ids=lambda b: f"{b.height}m-{b.mass}kg")
def test_segments_follow_the_table(body):
    """Each segment's mass, length, centre of mass and transverse radius of gyration are the
    table's fractions of the body's mass and stature."""
    for name, ratios in WINTER_2009.items():
        segment = body.segment(name)
        length = ratios.length * body.height
        assert segment.mass == pytest.approx(ratios.mass * body.mass, rel=1e-12)
        np.testing.assert_allclose(segment.com, [0.0, -ratios.com * length, 0.0], atol=1e-15)
        transverse = max(segment.inertia[0, 0], segment.inertia[2, 2])
        assert np.sqrt(transverse / segment.mass) == pytest.approx(ratios.gyration * length)
        if name != "hand":
            assert segment.length == pytest.approx(length, rel=1e-12)


def test_forearm_to_upper_arm_ratio_and_hand_centre():
    """Forearm / upper arm = 0.146 / 0.186 = 0.785; the hand's CoM 0.506 x 0.108 H past the wrist
    (9.56 cm at 1.75 m: the issue's 16.1 cm is gone)."""
    body = Anthropometry()
    assert body.forearm_length / body.upper_arm_length == pytest.approx(0.785, abs=1e-3)
    assert body.hand_offset == pytest.approx(0.506 * 0.108 * 1.75, rel=1e-12)
    assert body.hand_offset == pytest.approx(0.0956, abs=1e-4)


def test_table_elbow_torque_is_the_issues_figure():
    """The table's elbow gravity torque for 1.75 m, 75 kg, forearm horizontal: 2.84 N·m."""
    assert elbow_gravity_torque(1.75, 75.0) == pytest.approx(2.843, abs=1e-3)


@pytest.mark.parametrize("side", ["right", "left"])
@pytest.mark.parametrize("body", BODIES[:2], ids=["default", "small"])
def test_fitted_arm_gravity_matches_the_table(body, side):
    """Pinocchio's gravity torque of the fitted arm about the elbow, upper arm hanging and
    forearm horizontal, equals the table's hand computation (both arms)."""
    exo = load_exoskeleton(anthropometry=Anthropometry(body.height, body.mass, side=side))
    q = np.zeros(exo.arm_model.nq)
    q[3] = np.pi / 2
    gravity = pin.computeGeneralizedGravity(exo.arm_model, exo.arm_model.createData(), q)
    expected = elbow_gravity_torque(body.height, body.mass)
    assert abs(gravity[3]) == pytest.approx(expected, rel=1e-9)
    # the same torque about the shoulder's flexion axis (the upper arm hangs: no moment of its own)
    assert abs(gravity[1]) == pytest.approx(expected, rel=1e-9)


def test_unknown_side_refused():
    """Only the right and the left arm exist; anything else lists them."""
    with pytest.raises(ParameterError, match="side = 'middle'.*right.*left"):
        Anthropometry(side="middle")
