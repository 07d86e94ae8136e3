"""Tests of exo_vsa.robot.patient: human-model segments and the scaling law."""

from __future__ import annotations

import numpy as np
import pytest

from exo_vsa.exceptions import ParameterError
from exo_vsa.robot.patient import (
    Anthropometry,
    human_urdf_path,
    reference_segments,
)


def test_reference_read_from_example_robot_data():
    """The segments come from example-robot-data's human.urdf (right arm figures)."""
    assert human_urdf_path().is_file()
    total, segments = reference_segments()
    assert total == pytest.approx(74.712)
    assert segments["upper_arm"].mass == pytest.approx(1.8)
    assert segments["forearm"].mass == pytest.approx(1.28)
    assert segments["hand"].mass == pytest.approx(0.45)
    assert segments["upper_arm"].length == pytest.approx(0.276)
    assert segments["forearm"].length == pytest.approx(0.287)


def test_scaling_law():
    """Mass ∝ M, lengths and centres of mass ∝ H, inertia ∝ M H² (Winter's proportional law)."""
    small, big = Anthropometry(1.60, 60.0), Anthropometry(1.92, 90.0)
    for name in ("upper_arm", "forearm", "hand"):
        a, b = small.segment(name), big.segment(name)
        assert b.mass / a.mass == pytest.approx(90.0 / 60.0)
        assert b.length / a.length == pytest.approx(1.92 / 1.60)
        assert b.com[1] / a.com[1] == pytest.approx(1.92 / 1.60)
        np.testing.assert_allclose(b.inertia / a.inertia, (90.0 / 60.0) * (1.92 / 1.60) ** 2)


def test_scaled_inertias_physical():
    """Every scaled segment inertia is positive definite and obeys the triangle inequality."""
    for patient in (Anthropometry(), Anthropometry(1.2, 35.0), Anthropometry(2.2, 200.0)):
        for name in ("upper_arm", "forearm", "hand"):
            moments = np.linalg.eigvalsh(patient.segment(name).inertia)
            assert moments[0] > 0 and moments[0] + moments[1] >= moments[2]


def test_default_is_50th_percentile_adult():
    """The default patient: 1.75 m, 75 kg; arm 5.0 % of body mass (Winter), 0.58 m to the wrist."""
    patient = Anthropometry()
    assert (patient.height, patient.mass) == (1.75, 75.0)
    assert patient.arm_mass / patient.mass == pytest.approx(0.050, rel=1e-9)
    assert patient.upper_arm_length + patient.forearm_length == pytest.approx(0.581, abs=1e-3)


@pytest.mark.parametrize(
    ("field", "kwargs", "match"),
    [
        ("height", {"height": 0.5}, r"height = 0.5 is invalid: expected a number in \[1.2, 2.2\]"),
        ("height", {"height": float("nan")}, "height = nan is invalid"),
        ("mass", {"mass": 500.0}, r"mass = 500.0 is invalid: expected a number in \[35.0, 200.0\]"),
        ("mass", {"mass": True}, "mass = True is invalid"),
    ],
)
def test_bad_patient_refused(field, kwargs, match):
    """An out-of-range or non-numeric height or mass is a ParameterError naming the field."""
    with pytest.raises(ParameterError, match=match) as info:
        Anthropometry(**kwargs)
    assert info.value.field == field


def test_unknown_segment_refused():
    """Asking for a segment that does not exist lists the valid ones."""
    with pytest.raises(ParameterError, match="segment = 'thigh'"):
        Anthropometry().segment("thigh")


def test_patient_is_a_deprecated_alias_of_anthropometry():
    """Constructing Patient warns (DeprecationWarning) and gives an Anthropometry."""
    from exo_vsa.robot import Patient

    with pytest.warns(DeprecationWarning, match="Anthropometry"):
        body = Patient(1.8, 80.0)
    assert isinstance(body, Anthropometry) and body.height == 1.8


def test_load_exoskeleton_takes_the_body_size_under_either_name():
    """patient= (the old contract) and anthropometry= fit the same lengths; both is refused."""
    from exo_vsa.exceptions import ParameterError
    from exo_vsa.robot import load_exoskeleton

    body = Anthropometry(1.9, 85.0)
    old, new = load_exoskeleton(patient=body), load_exoskeleton(anthropometry=body)
    assert old.urdf_xml == new.urdf_xml and new.anthropometry == body
    with pytest.raises(ParameterError, match="anthropometry"):
        load_exoskeleton(patient=body, anthropometry=body)


def test_a_behaviour_model_is_refused_as_a_body_size():
    """load_exoskeleton(anthropometry=<a PatientModel>) names the type it expects."""
    from exo_vsa.exceptions import ParameterError
    from exo_vsa.patients import RelaxedArm
    from exo_vsa.robot import load_exoskeleton

    with pytest.raises(ParameterError, match="Anthropometry"):
        load_exoskeleton(anthropometry=RelaxedArm())
