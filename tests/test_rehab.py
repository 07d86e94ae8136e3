"""Rehabilitation tasks in the closed-loop simulator (exo + arm, four DSO-VSAs, allocator)."""

import pytest

from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import simulate
from exo_vsa.tasks import TASKS, PassiveROMTask, TransparentParams, TransparentTask

#: Stated bounds (measured values in the comments, default exo and patient).
PASSIVE_ROM_RMS_BOUND = 0.02  # [rad] (measured 0.0045 rad = 0.26 deg over 4 s)
TRANSPARENT_RMS_BOUND = 0.3  # [N·m] (measured 0.17 N·m over 5 s)


@pytest.fixture(scope="module")
def exo():
    """The default exoskeleton with its 50th-percentile patient."""
    return load_exoskeleton()


def test_passive_rom_tracks_its_reference(exo):
    """Passive ROM at 3000 N·m/rad tracks the minimum-jerk reference within the bound."""
    log = simulate(exo, PassiveROMTask(), 4.0)
    assert log.metrics["tracking_rms_joint_rad"] < PASSIVE_ROM_RMS_BOUND
    assert log.metrics["hard_stop_ticks"] == 0
    assert log.metrics["allocator_failures"] == 0


def test_transparent_mode_is_transparent(exo):
    """Transparent RMS interaction torque < bound and <= half of the same motion at 2000."""
    soft = simulate(exo, TransparentTask(), 5.0).metrics
    stiff = simulate(exo, TransparentTask(params=TransparentParams(joint_stiffness=2000.0)), 5.0)
    assert soft["interaction_torque_rms_Nm"] < TRANSPARENT_RMS_BOUND
    assert soft["interaction_torque_rms_Nm"] <= 0.5 * stiff.metrics["interaction_torque_rms_Nm"]
    assert soft["hard_stop_ticks"] == 0


@pytest.mark.parametrize("name", sorted(TASKS))
def test_every_task_runs_briefly(exo, name):
    """Every registered task runs 0.5 s with finite states and all common metrics."""
    log = simulate(exo, TASKS[name](), 0.5)
    assert log.error is None and len(log) == 500
    for key in ("tracking_rms_joint_rad", "max_deflection_fraction", "allocator_failures"):
        assert key in log.metrics
    assert log.metrics["allocator_failures"] == 0


def test_a_spasm_is_carried_by_a_stiff_drive(exo):
    """A 15 N·m elbow spasm at 3000 N·m/rad: the exo takes it, peak interaction ~ spasm torque.

    (The issue's claim that a low stiffness lowers this peak does not hold for a step-like
    spasm on an underdamped series spring: see ``demos/exo_spasm_compliance.py``.)
    """
    import numpy as np

    from exo_vsa.patients import CompositePatient, RelaxedArm, SpasmEvent, SpasmParams
    from exo_vsa.tasks import PassiveROMParams

    spasm = SpasmParams(joint=3, onset=1.0, duration=0.8, torque=15.0, rise_time=0.05)
    patient = CompositePatient([RelaxedArm(), SpasmEvent(spasm)])
    task = PassiveROMTask(params=PassiveROMParams(joint_stiffness=3000.0))
    log = simulate(exo, task, 2.2, patient=patient)
    during = (log.t >= 1.0) & (log.t <= 2.0)
    peak = np.abs(log.interaction_torque[during, 3]).max()
    assert 0.85 * spasm.torque < peak < 1.15 * spasm.torque
    assert log.metrics["hard_stop_ticks"] == 0
