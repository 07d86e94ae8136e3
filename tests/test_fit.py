"""Tests of exo_vsa.robot.fit and ``exo-vsa fit``: lengths, reload, standalone URDF."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exo_vsa.cli import main
from exo_vsa.exceptions import URDFError
from exo_vsa.robot import Anthropometry, default_urdf_path, load_exoskeleton
from exo_vsa.robot.fit import fit_urdf

POSTURES = [np.zeros(4), np.radians([20, 30, 0, 90]), np.radians([80, -20, 40, 120])]


def test_lengths_move_the_hand():
    """A taller patient lengthens both segments: the hand hangs lower by exactly the difference."""
    short = load_exoskeleton(patient=Anthropometry(1.55, 60.0))
    tall = load_exoskeleton(patient=Anthropometry(1.95, 95.0))
    reach = {
        e: e.patient.upper_arm_length + e.patient.forearm_length + e.patient.hand_offset
        for e in (short, tall)
    }
    for exo in (short, tall):
        np.testing.assert_allclose(exo.hand_position(np.zeros(4)), [0, 0, -reach[exo]], atol=1e-12)
    assert reach[tall] - reach[short] == pytest.approx(reach[short] * (1.95 / 1.55 - 1))
    # Elbow at 90 deg: the forearm points forward, so x is the forearm + hand, z the upper arm.
    bent = np.radians([0, 0, 0, 90])
    for exo in (short, tall):
        p = exo.patient
        np.testing.assert_allclose(
            exo.hand_position(bent),
            [p.forearm_length + p.hand_offset, 0, -p.upper_arm_length],
            atol=1e-12,
        )


def test_fit_moves_cuffs_and_elbow_actuator():
    """The elbow joint, elbow actuator and cuffs sit at the patient's proportions."""
    exo = load_exoskeleton(patient=Anthropometry(1.90, 85.0))
    data = exo.model.createData()
    pin.framesForwardKinematics(exo.model, data, np.zeros(4))
    p = exo.patient

    def z(frame: str) -> float:
        return float(data.oMf[exo.model.getFrameId(frame)].translation[2])

    assert z("upper_arm_cuff") == pytest.approx(-p.upper_arm_length / 2)
    assert z("elbow_actuator") == pytest.approx(-p.upper_arm_length)
    assert z("forearm_cuff") == pytest.approx(-p.upper_arm_length - 0.6 * p.forearm_length)


def test_written_urdf_reloads_identically(tmp_path: Path):
    """The written URDF reloads (plain Pinocchio and our loader) to the same M(q) and g(q)."""
    out = tmp_path / "patient.urdf"
    assert main(["fit", "--height", "1.82", "--mass", "81", "--out", str(out)]) == 0
    original = load_exoskeleton(patient=Anthropometry(1.82, 81.0))
    plain = pin.buildModelFromUrdf(str(out))
    reloaded = load_exoskeleton(out)
    assert reloaded.joint_names == original.joint_names
    for q in POSTURES:
        m_ref = pin.crba(original.model, original.model.createData(), q)
        for model in (plain, reloaded.model):
            data = model.createData()
            np.testing.assert_allclose(pin.crba(model, data, q), m_ref, atol=1e-9)
            np.testing.assert_allclose(
                pin.computeGeneralizedGravity(model, data, q), original.gravity(q), atol=1e-9
            )
        np.testing.assert_allclose(
            reloaded.interaction_torque(q, np.ones(4), np.ones(4)),
            original.interaction_torque(q, np.ones(4), np.ones(4)),
            atol=1e-9,
        )


def test_written_urdf_is_standalone(tmp_path: Path):
    """The fitted file has no mesh references, keeps the transmissions, and passes the guard."""
    out = tmp_path / "p.urdf"
    main(["fit", "--height", "1.70", "--mass", "70", "--out", str(out)])
    text = out.read_text()
    assert "<mesh" not in text and "package://" not in text
    assert text.count("<transmission") == 4
    assert "patient_upper_arm" in text


def test_fit_cli_refuses_bad_patient(tmp_path: Path, capsys):
    """exo-vsa fit with an impossible height exits 2 with the ParameterError message."""
    code = main(["fit", "--height", "3.0", "--mass", "80", "--out", str(tmp_path / "x.urdf")])
    assert code == 2
    assert "height = 3.0 is invalid" in capsys.readouterr().err
    assert not (tmp_path / "x.urdf").exists()


def test_fit_needs_the_exoskeleton_parts():
    """Fitting a URDF that lacks the elbow joint names the missing joint."""
    text = default_urdf_path().read_text().replace('name="elbow_flexion"', 'name="elbow"')
    with pytest.raises(URDFError, match="joint 'elbow_flexion': missing"):
        fit_urdf(text, Anthropometry())


def test_fitted_file_refuses_a_second_patient(tmp_path: Path):
    """A URDF that already carries an arm is not fitted again."""
    out = tmp_path / "p.urdf"
    main(["fit", "--out", str(out)])
    with pytest.raises(URDFError, match="already carries a patient's arm"):
        load_exoskeleton(out, patient=Anthropometry())


@settings(max_examples=15, deadline=None)
@given(
    height=st.floats(min_value=1.2, max_value=2.2),
    mass=st.floats(min_value=35.0, max_value=200.0),
)
def test_fit_conserves_mass_and_reach(height, mass):
    """For any patient: total mass = exoskeleton + arm, and q = 0 reach = the arm's length."""
    patient = Anthropometry(height, mass)
    exo = load_exoskeleton(patient=patient)
    alone = load_exoskeleton(patient=patient, attach_arm=False)
    total = sum(i.mass for i in exo.model.inertias)
    assert total == pytest.approx(sum(i.mass for i in alone.model.inertias) + patient.arm_mass)
    reach = patient.upper_arm_length + patient.forearm_length + patient.hand_offset
    assert exo.hand_position(np.zeros(4))[2] == pytest.approx(-reach, abs=1e-12)


BAR_INERTIAL = (
    '      <mass value="0.45"/>\n'
    '      <inertia ixx="0.00315735" ixy="0" ixz="0" iyy="0.00315735" iyz="0" izz="5.0625e-05"/>'
)


def spoiled_bar(mass: str, ixx: str, iyy: str, izz: str) -> str:
    """The exoskeleton URDF with the upper-arm bar's mass and inertia replaced."""
    text = default_urdf_path().read_text()
    assert BAR_INERTIAL in text
    return text.replace(
        BAR_INERTIAL,
        f'      <mass value="{mass}"/>\n'
        f'      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>',
        1,
    )


def test_fit_cli_refuses_a_massless_bar_and_writes_nothing(tmp_path: Path, capsys):
    """A bar with mass 0 and a zero inertia: exit 2 naming the link, no URDF (no 'nan') written."""
    source = tmp_path / "exo.urdf"
    source.write_text(spoiled_bar("0", "0", "0", "0"))
    out = tmp_path / "fitted.urdf"
    assert main(["fit", "--urdf", str(source), "--out", str(out)]) == 2
    assert "link 'upper_arm_link': mass = 0.0 kg must be finite and > 0" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("mass", "ixx", "iyy", "izz", "match"),
    [
        ("0", "0", "0", "0", "mass = 0.0 kg"),
        ("-1", "0.01", "0.01", "0.001", "mass = -1.0 kg"),
        ("nan", "0.01", "0.01", "0.001", "mass = nan kg"),
        ("0.45", "0.01", "0.01", "0", "positive definite"),
        ("0.45", "0.01", "0.01", "-0.001", "positive definite"),
        ("0.45", "nan", "0.01", "0.001", "must be finite"),
    ],
)
def test_fit_refuses_bars_that_would_give_nan(mass, ixx, iyy, izz, match):
    """fit_urdf (trusting its caller) refuses a bar without positive mass or definite inertia."""
    with pytest.raises(URDFError, match=match) as info:
        fit_urdf(spoiled_bar(mass, ixx, iyy, izz), Anthropometry())
    assert info.value.element == "link 'upper_arm_link'"


def test_every_fitted_number_is_finite():
    """check_finite accepts the fitted URDF and refuses one with a 'nan' attribute, naming it."""
    from exo_vsa.robot.fit import check_finite

    fitted = fit_urdf(default_urdf_path().read_text(), Anthropometry())
    assert check_finite(fitted) == fitted
    spoiled = re.sub(r'ixx="[^"]*"', 'ixx="nan"', fitted, count=1)
    with pytest.raises(URDFError, match="ixx = 'nan' is not finite") as info:
        check_finite(spoiled)
    assert info.value.element.startswith("link '") and info.value.element.endswith("<inertia>")
