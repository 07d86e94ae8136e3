"""Tests of exo_vsa.robot.loader and ExoModel: the default exoskeleton and any serial URDF."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree

from exo_vsa.actuator import DSOVSAParams
from exo_vsa.exceptions import ParameterError, URDFError
from exo_vsa.robot import Anthropometry, default_urdf_path, load_exoskeleton
from exo_vsa.robot.loader import EXO_JOINTS

G = 9.81  # [m/s²] Pinocchio's default gravity
ABD, FLEX, ROT, ELBOW = range(4)


@pytest.fixture(scope="module")
def exo():
    """The default exoskeleton with the default patient."""
    return load_exoskeleton()


def ur5_path() -> Path:
    """example-robot-data's UR5 URDF."""
    from example_robot_data.robots_loader import getModelPath

    sub = "ur_description/urdf/ur5_robot.urdf"
    return Path(getModelPath(sub)) / sub


def posture(abd=0.0, flex=0.0, rot=0.0, elbow=0.0) -> np.ndarray:
    """A configuration from angles in degrees."""
    return np.radians([abd, flex, rot, elbow])


def test_default_joints_in_contract_order(exo):
    """Four actuated revolute joints in the contract order, configuration indices 0..3."""
    assert exo.joint_names == EXO_JOINTS
    assert exo.model.nq == exo.model.nv == 4
    assert exo.q_indices == exo.v_indices == (0, 1, 2, 3)
    kinds = [exo.model.joints[exo.model.getJointId(n)].shortname() for n in exo.joint_names]
    assert all(kind.startswith("JointModelR") for kind in kinds), kinds
    assert exo.hand_frame == "hand"
    assert exo.model.frames[exo.hand_frame_id].name == "hand"


def test_actuators_and_limits(exo):
    """One DSOVSAParams per joint; effort = nominal torque, velocity = 43 rpm; ROM limits."""
    assert len(exo.actuator_params) == 4
    assert all(p == DSOVSAParams() for p in exo.actuator_params)
    np.testing.assert_allclose(exo.effort, [p.nominal_torque for p in exo.actuator_params])
    np.testing.assert_allclose(exo.velocity, 43 * 2 * math.pi / 60, atol=1e-6)
    np.testing.assert_allclose(np.degrees(exo.lower), [-30, -60, -90, 0], atol=1e-4)
    np.testing.assert_allclose(np.degrees(exo.upper), [180, 180, 70, 150], atol=1e-4)


def test_no_motor_inertia_in_armature(exo):
    """Motor inertia sits behind the spring: Pinocchio's armature stays zero."""
    assert np.all(np.asarray(exo.model.armature) == 0.0)


def urdf_masses(path: Path) -> dict[str, float]:
    """Link masses read straight from the URDF text."""
    root = etree.fromstring(path.read_bytes())
    return {
        link.get("name"): float(link.find("inertial/mass").get("value"))
        for link in root.findall("link")
        if link.find("inertial") is not None
    }


def test_total_and_segment_masses(exo):
    """Total and per-body masses = the URDF's links + the patient's segments."""
    masses = urdf_masses(default_urdf_path())
    patient = exo.patient
    arm = {n: patient.segment(n).mass for n in ("upper_arm", "forearm", "hand")}
    total = sum(inertia.mass for inertia in exo.model.inertias)
    assert total == pytest.approx(sum(masses.values()) + sum(arm.values()), rel=1e-12)
    body = {n: exo.model.inertias[exo.model.getJointId(n)].mass for n in EXO_JOINTS}
    assert body["shoulder_abduction"] == pytest.approx(
        masses["shoulder_abduction_link"] + masses["shoulder_flexion_actuator"]
    )
    assert body["shoulder_flexion"] == pytest.approx(
        masses["shoulder_flexion_link"] + masses["shoulder_rotation_actuator"]
    )
    assert body["shoulder_rotation"] == pytest.approx(
        masses["upper_arm_link"]
        + masses["upper_arm_cuff"]
        + masses["elbow_actuator"]
        + arm["upper_arm"]
    )
    assert body["elbow_flexion"] == pytest.approx(
        masses["forearm_link"] + masses["forearm_cuff"] + arm["forearm"] + arm["hand"]
    )
    # Each DSO-VSA: 1.24 kg without motors + 0.30 kg (EC frameless DT50 M) + 0.47 kg (EC 60 flat).
    assert masses["elbow_actuator"] == pytest.approx(1.24 + 0.30 + 0.47)


def test_sign_convention_flexion(exo):
    """Positive shoulder flexion moves the hand forward (+x) and up (+z)."""
    delta = exo.hand_position(posture(flex=20)) - exo.hand_position(posture())
    assert delta[0] > 0.05 and delta[2] > 0.01 and abs(delta[1]) < 1e-12


def test_sign_convention_abduction(exo):
    """Positive abduction moves the (right) hand laterally (-y) and up."""
    delta = exo.hand_position(posture(abd=20)) - exo.hand_position(posture())
    assert delta[1] < -0.05 and delta[2] > 0.01 and abs(delta[0]) < 1e-12


def test_sign_convention_elbow(exo):
    """Positive elbow flexion brings the hand toward the shoulder (and forward)."""
    straight, bent = exo.hand_position(posture()), exo.hand_position(posture(elbow=90))
    assert np.linalg.norm(bent) < np.linalg.norm(straight) - 0.1
    assert bent[0] > 0.2


def test_sign_convention_rotation(exo):
    """Positive shoulder rotation is internal: with the elbow at 90 deg the hand moves medially."""
    delta = exo.hand_position(posture(rot=20, elbow=90)) - exo.hand_position(posture(elbow=90))
    assert delta[1] > 0.05


def test_hand_at_zero_is_below_shoulder(exo):
    """At q = 0 the hand hangs straight below the shoulder at the patient's arm length."""
    p = exo.patient
    expected = p.upper_arm_length + p.forearm_length + p.hand_offset
    np.testing.assert_allclose(exo.hand_position(posture()), [0, 0, -expected], atol=1e-12)


def test_gravity_hand_computed_arm_abducted_horizontal(exo):
    """At 90 deg abduction, elbow straight, g[abduction] = sum m g lever, computed by hand."""
    p = exo.patient
    l_ua, l_fa = p.upper_arm_length, p.forearm_length
    # (mass [kg], height of its centre of mass along the hanging arm at q = 0 [m]).
    # With 90 deg abduction a point at height z moves to a lateral lever of -z.
    bodies = [
        (0.40, 0.04),  # flexion bracket
        (2.01, 0.08),  # rotation actuator
        (0.45, -l_ua / 2),  # upper-arm bar
        (0.25, -l_ua / 2),  # upper-arm cuff
        (2.01, -l_ua),  # elbow actuator
        (0.30, -l_ua - l_fa / 2),  # forearm bar
        (0.20, -l_ua - 0.6 * l_fa),  # forearm cuff
        (p.segment("upper_arm").mass, p.segment("upper_arm").com[1]),
        (p.segment("forearm").mass, -l_ua + p.segment("forearm").com[1]),
        (p.segment("hand").mass, -l_ua - l_fa + p.segment("hand").com[1]),
    ]
    expected = sum(m * G * -z for m, z in bodies)
    gravity = exo.gravity(posture(abd=90))
    assert gravity[ABD] == pytest.approx(expected, rel=1e-9)
    assert 15.0 < gravity[ABD] < exo.effort[ABD]  # holds the arm up, within the actuator


def test_gravity_signs(exo):
    """Holding the arm forward needs positive flexion torque; a forearm raised, elbow torque."""
    forward = exo.gravity(posture(flex=90))
    assert forward[FLEX] > 15.0
    bent = exo.gravity(posture(elbow=90))
    assert bent[ELBOW] > 1.0
    assert exo.gravity(posture(flex=-30))[FLEX] < 0.0


def test_hand_jacobian_matches_finite_differences(exo):
    """The Pinocchio hand Jacobian matches central differences of hand_position."""
    q = exo.neutral()
    jacobian = exo.hand_jacobian(q)
    step = 1e-6
    numeric = np.column_stack(
        [
            (exo.hand_position(q + step * e) - exo.hand_position(q - step * e)) / (2 * step)
            for e in np.eye(4)
        ]
    )
    np.testing.assert_allclose(jacobian, numeric, atol=1e-7)


def shoulder_axes(exo, q: np.ndarray) -> np.ndarray:
    """World directions of the three shoulder axes (columns), from Pinocchio's Jacobian."""
    jacobian = pin.computeFrameJacobian(
        exo.model, exo.data, q, exo.hand_frame_id, pin.LOCAL_WORLD_ALIGNED
    )
    return jacobian[3:, :3]


def test_gimbal_singularity_at_flexion_90(exo):
    """At 90 deg flexion the rotation axis is parallel to the abduction axis (gimbal lock)."""
    axes = shoulder_axes(exo, posture(abd=10, flex=90, elbow=30))
    assert np.linalg.norm(np.cross(axes[:, ABD], axes[:, ROT])) < 1e-12
    assert np.linalg.matrix_rank(axes, tol=1e-9) == 2


def test_neutral_is_safe(exo):
    """neutral() lies inside the limits and away from the gimbal singularity."""
    q = exo.neutral()
    assert np.all(q > exo.lower) and np.all(q < exo.upper)
    assert np.linalg.svd(shoulder_axes(exo, q), compute_uv=False)[-1] > 0.4
    assert np.linalg.matrix_rank(exo.hand_jacobian(q)) == 3


def test_combined_dynamics_is_exo_plus_arm(exo):
    """Combined inverse dynamics = exoskeleton alone + arm alone (same layout)."""
    exo_alone = load_exoskeleton(attach_arm=False)
    assert exo_alone.arm_model is None and exo_alone.patient == exo.patient
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = rng.uniform(exo.lower, exo.upper)
        v, a = rng.normal(size=4), rng.normal(size=4)
        combined = pin.rnea(exo.model, exo.data, q, v, a)
        arm = exo.interaction_torque(q, v, a)
        alone = pin.rnea(exo_alone.model, exo_alone.data, q, v, a)
        np.testing.assert_allclose(combined, alone + arm, atol=1e-9)
    arm_mass = sum(i.mass for i in exo.arm_model.inertias)
    assert arm_mass == pytest.approx(exo.patient.arm_mass)


def test_bad_configuration_refused(exo):
    """A configuration of the wrong size or with NaN is a ParameterError."""
    with pytest.raises(ParameterError, match="q = .* expected a finite array of shape \\(4,\\)"):
        exo.hand_position(np.zeros(3))
    with pytest.raises(ParameterError, match="finite array"):
        exo.hand_jacobian(np.array([0, np.nan, 0, 0]))


def test_repeat_load_gives_fresh_workspace(exo):
    """Each load returns its own Pinocchio data (the cache holds text, not workspaces)."""
    other = load_exoskeleton()
    assert other.data is not exo.data and other.model is not exo.model
    assert other.urdf_xml == exo.urdf_xml


def test_unknown_hand_frame_refused():
    """A hand frame that is not in the model is refused, listing the frames."""
    with pytest.raises(URDFError, match="hand_frame 'palm': not a frame of the model"):
        load_exoskeleton(hand_frame="palm")


def test_default_urdf_is_package_data():
    """The default URDF is found through the installed package (exo_vsa/urdf)."""
    path = default_urdf_path()
    assert path.is_file() and path.parent.name == "urdf"
    assert (path.parent / "exo_vsa_arm.actuators.toml").is_file()


def test_ur5_gets_one_actuator_per_joint():
    """example-robot-data's UR5 loads with six DSO-VSAs, no patient, hand = last link."""
    ur5 = load_exoskeleton(ur5_path())
    assert ur5.joint_names == (
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    )
    assert len(ur5.actuator_params) == 6
    assert ur5.patient is None and ur5.arm_model is None
    assert ur5.hand_frame == "tool0"
    assert ur5.hand_jacobian(ur5.neutral()).shape == (3, 6)


def test_ur5_without_transmissions_actuates_every_revolute(tmp_path: Path):
    """With no <transmission>, every revolute joint gets a DSO-VSA."""
    text = re.sub(r"<transmission.*?</transmission>", "", ur5_path().read_text(), flags=re.S)
    path = tmp_path / "ur5.urdf"
    path.write_text(text)
    assert len(load_exoskeleton(path, hand_frame="ee_link").joint_names) == 6


def test_patient_for_cuffless_urdf_refused():
    """Asking to strap a patient into a URDF without cuffs is refused."""
    with pytest.raises(URDFError, match="patient: the URDF has no cuff links"):
        load_exoskeleton(ur5_path(), patient=Anthropometry())


def test_ur5_neutral_inside_limits_and_regular():
    """The UR5's neutral posture is inside its limits with a full-rank hand Jacobian."""
    ur5 = load_exoskeleton(ur5_path())
    q = ur5.neutral()
    assert np.all(q >= ur5.lower) and np.all(q <= ur5.upper)
    assert np.linalg.svd(ur5.hand_jacobian(q), compute_uv=False)[-1] > 0.02


def test_limit_arrays_are_read_only(exo):
    """The limit arrays cannot be modified in place (the model is shared by its users)."""
    with pytest.raises(ValueError, match="read-only"):
        exo.upper[0] = 10.0
    q = exo.neutral()
    q[0] = 1.0
    assert exo.neutral()[0] != 1.0


def test_fitted_urdf_is_cached_and_read_back_without_yourdfpy(tmp_path, monkeypatch):
    """The fit is written to the cache once; a fresh process reads the same texts back without
    importing yourdfpy (0.5 s of trimesh and scipy); a damaged entry is fitted again; another
    body size is another entry."""
    import subprocess
    import sys

    from exo_vsa.robot import Anthropometry, loader

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    text = loader.default_urdf_path().read_text()
    fresh = loader.fitted_urdf(text, Anthropometry(), True)
    entries = list((tmp_path / "exo_vsa" / "fitted").iterdir())
    assert len(entries) == 1 and fresh[1] is not None
    script = (
        "import sys; from exo_vsa.robot import loader, Anthropometry;"
        "text = loader.default_urdf_path().read_text();"
        "xml, arm = loader.fitted_urdf(text, Anthropometry(), True);"
        "print(int('yourdfpy' in sys.modules), len(xml), len(arm))"
    )
    env = {**__import__("os").environ, "XDG_CACHE_HOME": str(tmp_path)}
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == ["0", str(len(fresh[0])), str(len(fresh[1]))]
    entries[0].write_text("{not json")
    assert loader.fitted_urdf(text, Anthropometry(), True) == fresh
    taller = loader.fitted_urdf(text, Anthropometry(height=1.9), True)
    assert taller[0] != fresh[0]
    assert len(list((tmp_path / "exo_vsa" / "fitted").iterdir())) == 2
    # a cache folder others may write is not read: a planted entry is ignored
    import json
    import os

    planted = json.dumps({"xml": fresh[0].replace('upper="', 'upper="6.0" old="'), "arm_xml": None})
    entries[0].write_text(planted)
    os.chmod(tmp_path / "exo_vsa" / "fitted", 0o777)
    assert loader.fitted_urdf(text, Anthropometry(), True) == fresh
