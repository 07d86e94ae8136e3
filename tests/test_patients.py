"""Behavioural patient models: relaxed arm, voluntary effort, spasticity, spasm, composite."""

import numpy as np
import pinocchio as pin
import pytest

from exo_vsa.exceptions import ParameterError
from exo_vsa.patients import (
    CompositePatient,
    PassiveArmParams,
    RelaxedArm,
    SpasmEvent,
    SpasmParams,
    Spasticity,
    SpasticityParams,
    VoluntaryEffort,
    VoluntaryParams,
    spasm_profile,
)
from exo_vsa.robot import load_exoskeleton


@pytest.fixture(scope="module")
def exo():
    return load_exoskeleton()


def test_relaxed_arm_is_a_restoring_spring_damper(exo):
    """Near-zero torque at rest (stops < 2e-3 N·m), restoring about it, opposing velocity."""
    arm = RelaxedArm()
    arm.reset(exo)
    rest = np.array(arm.params.rest)
    np.testing.assert_allclose(arm.torque(0.0, rest, np.zeros(4)), 0.0, atol=2e-3)
    tau = arm.torque(0.0, rest + 0.1, np.zeros(4)).copy()
    assert np.all(tau < 0.0)
    tau_v = arm.torque(0.0, rest, np.ones(4)).copy()
    np.testing.assert_allclose(tau_v, -np.array(arm.params.damping), atol=2e-3)


def test_relaxed_arm_stiffens_at_end_of_range(exo):
    """The exponential stop makes the moment grow faster than linear beyond q_u."""
    arm = RelaxedArm()
    arm.reset(exo)
    q = np.array(arm.params.rest)
    q_far = q.copy()
    q_far[3] = arm.params.upper[3] + 0.1
    q_near = q.copy()
    q_near[3] = arm.params.upper[3] - 0.1
    slope = arm.params.stiffness[3]
    far = -arm.torque(0.0, q_far, np.zeros(4))[3]
    near = -arm.torque(0.0, q_near, np.zeros(4))[3]
    assert far - near > 3.0 * slope * 0.2


def test_voluntary_full_impairment_gives_zero(exo):
    """Impairment 1 (paralysed) gives exactly zero voluntary torque."""
    patient = VoluntaryEffort(1.0, lambda t: (np.ones(4), np.ones(4)))
    patient.reset(exo)
    np.testing.assert_array_equal(patient.torque(0.0, np.zeros(4), np.zeros(4)), 0.0)


def test_voluntary_scales_with_impairment_and_saturates(exo):
    """Torque is (1 - impairment) times the healthy PD + own-gravity, saturated at strength."""
    q = exo.neutral()
    q_des = q + np.array([0.05, -0.05, 0.02, 0.1])
    healthy = VoluntaryEffort(0.0, lambda t: (q_des, np.zeros(4)))
    half = VoluntaryEffort(0.5, lambda t: (q_des, np.zeros(4)))
    healthy.reset(exo)
    half.reset(exo)
    tau_h = healthy.torque(0.0, q, np.zeros(4)).copy()
    kp = np.array(VoluntaryParams().stiffness)
    arm_gravity = pin.computeGeneralizedGravity(exo.arm_model, exo.arm_model.createData(), q)
    np.testing.assert_allclose(tau_h, kp * (q_des - q) + arm_gravity, rtol=1e-12)
    np.testing.assert_allclose(half.torque(0.0, q, np.zeros(4)), 0.5 * tau_h, rtol=1e-12)
    far = VoluntaryEffort(0.0, lambda t: (q + 10.0, np.zeros(4)))
    far.reset(exo)
    np.testing.assert_allclose(far.torque(0.0, q, np.zeros(4)), VoluntaryParams().strength)


def test_voluntary_rejects_bad_impairment():
    """Impairment outside [0, 1] raises ParameterError naming the field."""
    with pytest.raises(ParameterError, match="impairment"):
        VoluntaryEffort(1.5)


def test_spasticity_zero_below_threshold_and_linear_above(exo):
    """No reflex below the stretch-velocity threshold; above, it grows with K_s (v - v_th)."""
    reflex = Spasticity()
    reflex.reset(exo)
    p = SpasticityParams()
    sign, threshold, gain = (np.array(x) for x in (p.stretch_sign, p.threshold, p.gain))
    slow = 0.9 * threshold * sign
    np.testing.assert_array_equal(reflex.torque(0.0, np.zeros(4), slow), 0.0)
    shortening = -3.0 * threshold * sign
    np.testing.assert_array_equal(reflex.torque(0.0, np.zeros(4), shortening), 0.0)
    for factor in (1.5, 3.0):
        fast = factor * threshold * sign
        tau = reflex.torque(0.0, np.zeros(4), fast)
        np.testing.assert_allclose(tau, -sign * gain * (factor - 1.0) * threshold)
    # resists the stretch: opposite to the stretching velocity wherever gain > 0
    tau = reflex.torque(0.0, np.zeros(4), 3.0 * threshold * sign)
    assert np.all(tau * sign <= 0.0) and np.any(tau != 0.0)


def test_spasticity_rejects_bad_sign():
    """A stretch_sign other than +-1 raises ParameterError naming the field."""
    with pytest.raises(ParameterError, match="stretch_sign"):
        SpasticityParams(stretch_sign=(1.0, 0.0, 1.0, 1.0))


def test_short_state_or_intent_arrays_raise():
    """The compiled torque loops get arrays of the right size or a ParameterError first."""
    exo = load_exoskeleton()
    relaxed = RelaxedArm()
    relaxed.reset(exo)
    with pytest.raises(ParameterError, match="q"):
        relaxed.torque(0.0, np.zeros(3), np.zeros(3))
    voluntary = VoluntaryEffort(0.5, intent=lambda t: (np.zeros(2), np.zeros(2)))
    voluntary.reset(exo)
    with pytest.raises(ParameterError, match="intent"):
        voluntary.torque(0.0, np.zeros(4), np.zeros(4))


def test_a_stiff_spasm_yields_with_the_joint():
    """With muscle stiffness K_m the spasm torque falls linearly as the joint yields the way it
    pulls, vanishes after |T| / K_m, and equals the plain profile while the joint is held."""
    exo = load_exoskeleton()
    p = SpasmParams(joint=3, onset=0.0, duration=1.0, torque=-12.0, rise_time=0.1, stiffness=40.0)
    spasm = SpasmEvent(p)
    spasm.reset(exo)
    q, v = np.zeros(4), np.zeros(4)
    q[3] = 1.0
    assert spasm.torque(0.05, q, v)[3] == pytest.approx(spasm_profile(p, 0.05))  # held at onset
    assert spasm.onset_angle == 1.0
    for yielded in (0.0, 0.1, 0.2, 0.3):
        q[3] = 1.0 - yielded  # a negative torque pulls toward smaller angles
        assert spasm.torque(0.5, q, v)[3] == pytest.approx(-(12.0 - 40.0 * yielded))
    q[3] = 1.0 - 0.31
    assert spasm.torque(0.5, q, v)[3] == 0.0  # spent: a muscle only pulls
    spasm.reset(exo)
    assert spasm.onset_angle is None
    assert SpasmEvent(SpasmParams(onset=0.0)).params.stiffness == 0.0  # default: torque source


def test_spasm_profile_rises_holds_and_falls():
    """Zero before onset, the peak on the plateau, half at mid-rise, zero after the fall."""
    p = SpasmParams(joint=3, onset=1.0, duration=0.5, torque=-12.0, rise_time=0.1)
    assert spasm_profile(p, 0.99) == 0.0
    assert spasm_profile(p, 1.05) == pytest.approx(-6.0)
    assert spasm_profile(p, 1.3) == -12.0
    assert spasm_profile(p, 1.55) == pytest.approx(-6.0)
    assert spasm_profile(p, 1.61) == 0.0


def test_spasm_event_acts_on_one_joint(exo):
    """Only the chosen joint gets the spasm torque; a joint index out of range is refused."""
    event = SpasmEvent(SpasmParams(joint=1, onset=0.0, duration=1.0, torque=5.0))
    event.reset(exo)
    np.testing.assert_array_equal(event.torque(0.5, np.zeros(4), np.zeros(4)), [0, 5.0, 0, 0])
    with pytest.raises(ParameterError, match="joint"):
        SpasmEvent(SpasmParams(joint=7)).reset(exo)
    with pytest.raises(ParameterError, match="rise_time"):
        SpasmParams(duration=0.01, rise_time=0.1)


def test_composite_sums_models(exo):
    """CompositePatient's torque is the sum of its models' torques."""
    parts = [RelaxedArm(), Spasticity(), SpasmEvent(SpasmParams(onset=0.0))]
    composite = CompositePatient(parts)
    composite.reset(exo)
    q, v = exo.neutral(), np.array([2.0, -2.0, -2.0, -2.0])
    expected = sum(part.torque(0.5, q, v).copy() for part in parts)
    np.testing.assert_allclose(composite.torque(0.5, q, v), expected)
    with pytest.raises(ParameterError, match="models"):
        CompositePatient([])


def test_passive_params_reject_bad_fields():
    """Negative stiffness or a wrong-length field raises ParameterError naming it."""
    with pytest.raises(ParameterError, match="stiffness"):
        PassiveArmParams(stiffness=(-1.0, 1.0, 1.0, 1.0))
    with pytest.raises(ParameterError, match="damping"):
        PassiveArmParams(damping=(1.0, 1.0))


def test_default_patient_plus_spasticity_is_one_call():
    """patients.default(spasticity=True) and task.patient().with_spasticity() add the reflex."""
    from exo_vsa.patients import Spasticity, default
    from exo_vsa.tasks import AssistReachingTask

    for patient in (
        default(0.4, spasticity=True),
        AssistReachingTask().patient().with_spasticity(),
    ):
        assert isinstance(patient, CompositePatient)
        assert any(isinstance(m, Spasticity) for m in patient.models)
        assert "spasticity" in patient.name
    assert "spasticity" not in default(0.4).name


def test_body_size_passed_as_patient_model_is_a_typed_error():
    """simulate(..., patient=Anthropometry()) raises PatientTypeError naming both types."""
    from exo_vsa.exceptions import PatientTypeError
    from exo_vsa.patients import check_patient_model
    from exo_vsa.robot import Anthropometry, load_exoskeleton
    from exo_vsa.sim import simulate
    from exo_vsa.tasks import TransparentTask

    with pytest.raises(PatientTypeError, match="Anthropometry is the body size"):
        simulate(load_exoskeleton(), TransparentTask(), 0.1, patient=Anthropometry())
    with pytest.raises(PatientTypeError, match="PatientModel"):
        check_patient_model(Anthropometry())
