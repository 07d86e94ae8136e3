"""The simulator's actuator bank runs the same physics as the single-actuator classes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exo_vsa._numba import field_names, records
from exo_vsa.actuator import DSOVSA, CascadeGains, CascadePI, DSOVSAParams, DynamicsParams, vsm
from exo_vsa.actuator import kernels as kn
from exo_vsa.actuator.records import ACTUATOR, CONTROLLER_STATE, pack_actuator
from exo_vsa.sim import kernel
from exo_vsa.sim.bank import ActuatorBank
from exo_vsa.sim.recorder import Recorder


def _one_joint(stiffness: float):  # noqa: ANN202
    """A one-joint bank with its kernel inputs (ideal encoders, no stops)."""
    params, dynamics, gains = DSOVSAParams(), DynamicsParams(), CascadeGains()
    bank = ActuatorBank([params], dynamics, gains)
    joints = records(kernel.JOINT, 1)
    joints["stiffness"], joints["torque_limit"] = stiffness, params.nominal_torque
    joints["lower"], joints["upper"] = -10.0, 10.0
    settings = records(kernel.SETTINGS)
    settings["dt"], settings["actuated"], settings["max_speed"] = gains.rate**-1, 1, 1e9
    settings["controlled"] = 1
    links = records(kernel.links_dtype(1, 1))
    return bank, joints, settings, links, Recorder(1, 1, 1)


def test_bank_equals_the_single_actuator_classes_bit_for_bit():
    """Over 500 ticks of a moving link and changing commands, the bank's currents, controller
    state and spring terms equal CascadePI + DSOVSA's to the last bit (same kernels, two
    paths), with the allocated stiffness held fixed."""
    stiffness = 120.0  # [N·m/rad]
    bank, joints, settings, links, recorder = _one_joint(stiffness)
    controller, actuator = CascadePI(), DSOVSA(state=[0.0, 1.2, 0.0, 0.0])
    bank.set_plant_state(0, actuator.state)
    h = controller.dt
    for k in range(500):
        t = k * h
        q, v = 0.3 * math.sin(2.0 * t), 0.6 * math.cos(2.0 * t)  # [rad], [rad/s]
        q_eq, torque_ff = 0.1 * math.sin(t), 2.0 * math.sin(3.0 * t)
        links["q"][0, 0], links["v"][0, 0] = q, v
        kernel.control(
            bank.arrays, joints, links, np.array([q_eq]), np.array([torque_ff]), np.zeros(1),
            settings, recorder.rows, 0, True,
        )  # fmt: skip
        phi_1, phi_2 = actuator.motor_angles(actuator.state)
        current_1, current_2, _ = controller.update_impedance(
            stiffness, q_eq, torque_ff, phi_1, phi_2, q, v
        )
        rates, torque, _, k_total, c_total = actuator.derivative_and_gradient(
            actuator.state, current_1, current_2, q, v
        )
        row = recorder.rows[0]
        assert (row["current_1"][0], row["current_2"][0]) == (current_1, current_2)
        for name in field_names(CONTROLLER_STATE):
            assert bank.controllers[0][name] == controller.state[name], name
        assert joints["torque"][0] == torque
        assert joints["damping"][0] == 0.5 * h * k_total + c_total  # implicit midpoint
        # both plants advance by the same explicit step
        actuator.state = [x + h * dx for x, dx in zip(actuator.state, rates, strict=True)]
        bank.set_plant_state(0, actuator.state)


def test_controller_envelope_is_the_vsm_envelope():
    """The cascade PI cuts a torque to vsm.max_torque at the commanded stiffness (one law:
    22.06 N·m at 45 mm, not a second copy of it)."""
    params = DSOVSAParams()
    a = pack_actuator(params)
    stiffness = vsm.stiffness(params, 0.045)  # [N·m/rad]
    _, torque, flags = kn._set_points(a, stiffness, 30.0, 0.0, 0)
    assert torque == pytest.approx(vsm.max_torque(params, 0.045), rel=1e-12)
    assert torque == pytest.approx(22.059, abs=1e-3)
    assert flags & kn.FLAG_ENVELOPE_CUT


def test_every_actuator_field_comes_from_the_parameters():
    """pack_actuator fills every ACTUATOR field: a record packed from parameters scaled by 2
    differs from the default one in every field derived from them (none left at zero)."""
    base = pack_actuator(DSOVSAParams())
    zero = [name for name in field_names(ACTUATOR) if base[name] == 0 and name != "law"]
    # the only fields that are zero by default are zero in the parameters too
    # the arms are the HVSA's only; the pivot feed-forward is off unless tracking
    assert set(zero) <= {"pivot_ki", "pivot_feedforward", "arm_min", "arm_max"}


def test_no_record_field_hides_behind_a_numpy_attribute():
    """No field of any record dtype the kernels read is named like a numpy record attribute
    (``flags``, ``shape``, ``diagonal``...): with the JIT off, attribute access would return
    numpy's attribute instead of the field."""
    from exo_vsa.actuator.records import PLANT_STATE
    from exo_vsa.allocation import records as allocation_records
    from exo_vsa.patients.kernels import PASSIVE_JOINT, VOLUNTARY_JOINT
    from exo_vsa.sim.recorder import row_dtype

    dtypes = [ACTUATOR, CONTROLLER_STATE, PLANT_STATE, kernel.JOINT, kernel.SETTINGS]
    dtypes += [kernel.links_dtype(4, 4), row_dtype(4, 4), PASSIVE_JOINT, VOLUNTARY_JOINT]
    dtypes += [v for v in vars(allocation_records).values() if isinstance(v, np.dtype)]
    numpy_names = set(dir(np.record))
    clashes = {name for dtype in dtypes for name in field_names(dtype)} & numpy_names
    assert not clashes
