"""Tests of the torque-speed envelope and the torque loop's frequency response (model only)."""

import math

import numpy as np
import pytest

from exo_vsa.actuator.dynamics import DynamicsParams
from exo_vsa.actuator.motor import m1_dt50
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.experiments.frequency import torque_frequency_response, torque_speed_envelope


def test_envelope_at_rest_and_its_speed_limit_are_table_one():
    """Without a voltage limit: the rated torque at every speed up to the rated speed
    (DSOVSAParams' nominal_torque and nominal_speed, independently stated); with the drivers'
    supply voltages (the default) the same at rest, bent down by the back-EMF near the top."""
    from dataclasses import replace

    p = DSOVSAParams()
    unlimited = DynamicsParams(
        motor_1=replace(DynamicsParams().motor_1, supply_voltage=math.inf),
        motor_2=replace(DynamicsParams().motor_2, supply_voltage=math.inf),
    )
    envelope = torque_speed_envelope(p, unlimited)
    assert not envelope.voltage_limited
    np.testing.assert_allclose(envelope.torque, p.nominal_torque, rtol=1e-9)
    assert envelope.speed_limit == pytest.approx(p.nominal_speed, rel=1e-4)
    default = torque_speed_envelope(p)
    assert default.voltage_limited and default.torque[0] == pytest.approx(p.nominal_torque)
    assert default.torque[-1] < p.nominal_torque


def test_back_emf_line_when_the_motor_has_a_supply_voltage():
    """A finite supply voltage bends the envelope down: the ring's torque follows
    n1 k (V - k n1 w) / (R alpha) where that is below the continuous current."""
    from dataclasses import replace

    p = DSOVSAParams()
    m1 = m1_dt50()
    # No-load speed at 1.05x the speed limit: the line binds near the top of the range.
    voltage = m1.torque_constant * 1.05 * m1.max_speed
    motor = replace(m1, supply_voltage=voltage, resistance=0.5)
    sun = replace(DynamicsParams().motor_2, supply_voltage=math.inf)
    envelope = torque_speed_envelope(p, DynamicsParams(motor_1=motor, motor_2=sun))
    assert envelope.voltage_limited
    assert envelope.torque[0] == pytest.approx(p.nominal_torque)
    assert np.all(np.diff(envelope.torque) <= 1e-9) and envelope.torque[-1] < p.nominal_torque
    n1, w = abs(p.ratio_ring), envelope.speed[-1]
    current = (voltage - m1.torque_constant * n1 * w) / 0.5
    expected = n1 * m1.torque_constant * min(current, m1.continuous_current) / p.alpha
    assert envelope.torque[-1] == pytest.approx(min(expected, p.nominal_torque))


@pytest.fixture(scope="module")
def responses():
    """Frequency responses at a soft (20 mm) and a stiff (45 mm) pivot."""
    return [torque_frequency_response(pivot) for pivot in (0.020, 0.045)]


def test_torque_loop_tracks_slow_commands(responses):
    """At 0.5 Hz the link torque follows the command: gain within 1 dB, phase within 10 deg."""
    for response in responses:
        assert abs(20 * np.log10(response.gain[0])) < 1.0
        assert abs(response.phase_deg[0]) < 10.0


def test_stiffer_spring_gives_more_torque_bandwidth(responses):
    """The loop gain scales with the stiffness: the 45 mm bandwidth exceeds the 20 mm one, and
    both roll off (gain at 50 Hz below -3 dB)."""
    soft, stiff = responses
    assert stiff.stiffness > 10 * soft.stiffness
    assert stiff.bandwidth_hz > soft.bandwidth_hz > 0.5
    assert soft.gain[-1] < 10 ** (-3 / 20) and stiff.gain[-1] < 10 ** (-3 / 20)
