"""Rehabilitation tasks in the closed-loop simulator (exo + arm, four DSO-VSAs, allocator)."""

import pytest

from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import SimSettings, simulate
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


def _spasm_run(exo, elbow_stiffness: float, muscle_stiffness: float):  # noqa: ANN202
    """Passive ROM with a 15 N·m elbow flexor spasm at t = 1 s (0.8 s long, 50 ms rise), the
    elbow asked for ``elbow_stiffness`` [N·m/rad] and the shoulder for 3000; returns the log
    and the peak elbow interaction torque during the spasm [N·m].

    The arm welded and no rendered damping (``SimSettings(cuffs=False,
    rendered_damping=False)``): these tests isolate the drive's stiffness (the damped spasms
    are in ``tests/test_rendering.py``; with issue 12's damping the 40 N·m/rad elbow against
    the yielding spasm touches its deflection stop for 2 ticks, a 65 N·m peak, an open issue).
    With the cuffs the forearm cuff (about 70 N·m/rad about the elbow) is a spring in series
    and its ~6 Hz mode rings under the 50 ms rise: 21.8 N·m peak at the stiff drive; against
    the yielding spasm the cuff's own compliance lowers the rigid drive's peak to 7.6 N·m."""
    import numpy as np

    from exo_vsa.patients import CompositePatient, RelaxedArm, SpasmEvent, SpasmParams
    from exo_vsa.tasks import PassiveROMParams

    spasm = SpasmParams(
        joint=3, onset=1.0, duration=0.8, torque=15.0, rise_time=0.05, stiffness=muscle_stiffness
    )
    patient = CompositePatient([RelaxedArm(), SpasmEvent(spasm)])
    stiffness = (3000.0, 3000.0, 3000.0, elbow_stiffness)
    task = PassiveROMTask(params=PassiveROMParams(joint_stiffness=stiffness))
    log = simulate(
        exo, task, 2.2, patient=patient, settings=SimSettings(cuffs=False, rendered_damping=False)
    )
    during = (log.t >= 1.0) & (log.t <= 2.0)
    return log, float(np.abs(log.interaction_torque[during, 3]).max())


def test_a_spasm_is_carried_by_a_stiff_drive(exo):
    """A 15 N·m torque-source elbow spasm at 3000 N·m/rad: the drive carries it (peak
    interaction at least 85 % of the spasm) and, lightly damped, rings below the undamped step
    response's 2x (measured 1.28x: the second-order spring step no longer adds the numerical
    damping that held it within 15 % before)."""
    log, peak = _spasm_run(exo, 3000.0, 0.0)
    assert 0.85 * 15.0 < peak < 1.5 * 15.0
    assert log.metrics["hard_stop_ticks"] == 0


def test_a_low_stiffness_lowers_the_spasm_interaction_peak(exo):
    """A yielding spasm (muscle stiffness 40 N·m/rad): 40 N·m/rad at the elbow meets a peak
    interaction torque well below the rigid drive's (pivot at its 59 mm end), no stop hit."""
    from exo_vsa.actuator import vsm
    from exo_vsa.allocation import AllocatorSettings

    rigid = float(vsm.stiffness(exo.actuator_params[3], AllocatorSettings().pivot_max))
    rigid_log, rigid_peak = _spasm_run(exo, rigid, 40.0)
    soft_log, soft_peak = _spasm_run(exo, 40.0, 40.0)
    assert rigid_peak > 12.0  # the rigid drive meets (nearly) the whole spasm
    assert soft_peak < 0.7 * rigid_peak
    assert soft_log.metrics["hard_stop_ticks"] == 0 and rigid_log.metrics["hard_stop_ticks"] == 0


def test_a_torque_source_spasm_drives_a_soft_spring_into_its_stop(exo):
    """Why the muscle's stiffness matters: an ideal 15 N·m torque source on a 40 N·m/rad elbow
    spring (envelope ~13 N·m) bottoms it out, and the impact exceeds the rigid drive's peak."""
    log, peak = _spasm_run(exo, 40.0, 0.0)
    assert log.metrics["hard_stop_ticks"] > 0
    assert peak > 15.0
