"""Damping and hybrid fields rendered by the motors in the closed loop, measured at the hand
(push and ring-down), and the spasm peaks they give (``exo_vsa.sim.impedance``)."""

import math

import numpy as np
import pytest

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import SimSettings, simulate
from exo_vsa.tasks import Task

PUSH = 10.0  # [N]
PUSH_START, PUSH_END = 0.3, 0.8  # [s]: a 10 N step held 0.5 s, then released


@pytest.fixture(scope="module")
def exo():
    """The default exoskeleton with its patient's arm."""
    return load_exoskeleton()


class PushedHold(Task):
    """Hold the neutral posture at a joint stiffness (or a Cartesian target), gravity carried,
    and push the hand with ``PUSH`` N along ``direction`` between PUSH_START and PUSH_END."""

    name = "pushed-hold"

    def __init__(self, target_of, direction, force=PUSH) -> None:
        self.target_of = target_of  # (exo, gravity) -> ImpedanceTarget
        self.direction = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        self.force = force  # [N]

    def setup(self, exo, duration, dt):  # noqa: ANN001, ANN201
        self.prepare(exo, duration, dt)
        self.q0 = np.asarray(exo.neutral(), dtype=float)
        self.gravity = self.gravity_models.combined(self.q0)[list(exo.v_indices)]
        self._target = self.target_of(exo, self.gravity)
        return self.q0.copy()

    def target(self, t, q, v):  # noqa: ANN001, ANN201
        return self._target

    def command(self, t, q, v):  # noqa: ANN001, ANN201
        return self.q0, self.gravity

    def external_wrench(self, t, q, v):  # noqa: ANN001, ANN201
        if PUSH_START <= t < PUSH_END:
            return np.concatenate([self.force * self.direction, np.zeros(3)])
        return None


def ring_down(log, direction, force=PUSH):
    """``(stiffness [N/m], zeta [-])`` at the hand along ``direction``: the push's static
    displacement, and the logarithmic decrement of the release's successive extrema about
    the final rest position (the released displacement is the first extremum; successive
    extrema of opposite sign are half a period apart, so one period's decrement is twice
    their log ratio); zeta 1 if it does not overshoot by 2 % of the push."""
    t = log.t
    along = log.hand_position @ (np.asarray(direction) / np.linalg.norm(direction))
    before = float(np.mean(along[(t > PUSH_START - 0.1) & (t < PUSH_START)]))
    pushed = float(np.mean(along[(t > PUSH_END - 0.05) & (t < PUSH_END)]))
    rest = float(np.mean(along[t > t[-1] - 0.3]))
    stiffness = force / max(abs(pushed - before), 1e-12)
    after = along[t >= PUSH_END] - rest
    extrema = [after[0]]
    threshold = 0.02 * abs(after[0])
    for k in range(1, len(after) - 1):
        turning = (after[k] - after[k - 1]) * (after[k + 1] - after[k]) <= 0.0
        if turning and abs(after[k]) > threshold and np.sign(after[k]) != np.sign(extrema[-1]):
            extrema.append(after[k])
    if len(extrema) < 2:
        return stiffness, 1.0
    delta = 2.0 * math.log(abs(extrema[0]) / abs(extrema[1]))
    return stiffness, delta / math.sqrt(4.0 * math.pi**2 + delta**2)


def _hold(exo, stiffness, direction, ratio=None, dt=1e-3, cuffs=True):
    def target_of(exo, gravity):
        extra = {} if ratio is None else {"damping_ratio": ratio}
        return ImpedanceTarget(
            joint_stiffness=np.full(4, stiffness),
            joint_stiffness_weight=10.0,
            joint_torque=gravity,
            **extra,
        )

    settings = SimSettings(dt=dt, control_period=1e-3, progress=False, cuffs=cuffs)
    return simulate(exo, PushedHold(target_of, direction), 2.5, settings=settings)


#: Measured zeta with the default ratio 0.5, the arm welded (cuffs=False: the rendering against
#: the inertia it is resolved on; without damping 0.07-0.2, beating modes): joint stiffness
#: [N·m/rad] -> zeta for pushes along x (forward), y, z (up). Before the cuffs (issue 14):
#: 30: 0.69 / 0.49 / 0.26 (z: the envelope cuts gravity + push, 5 stop ticks);
#: 100: 0.58 / 0.73 / 0.60; 300: 0.39 / 0.77 / 0.60; 1000: 0.10 / 0.43 / 0.56 (x at 1000
#: N·m/rad, 14.6 kN/m at the hand: a link mode above the torque loop's bandwidth, not damped).
#: After the merge, welded: 30 y 0.49, 100 z 0.59, 300 z 0.55, 1000 z 0.31.
RING_DOWN_CASES = [(30.0, (0.0, 1.0, 0.0)), (100.0, (0.0, 0.0, 1.0)), (300.0, (0.0, 0.0, 1.0))]
#: With the compliant cuffs (default) the damping is raised through the cuffs' transmission and
#: capped by the exoskeleton links' own inertia (``allocation.damping.through_cuffs``,
#: ``cap_damping``) and reaches the arm through the cuffs' springs: measured 30 y 0.46,
#: 100 z 0.60, 300 z 0.37 (before the transmission rule 0.36 / 0.45 / 0.29). At 1000 z 0.15
#: and 3000 z 0.16: the arm rings on the cuffs, which are softer than those joints; no
#: impedance the joints render on their own links reaches that mode (the passive bound in
#: ``allocation.damping``), the cuffs' padding damps it.
CUFFED_RING_DOWN_CASES = [
    (30.0, (0.0, 1.0, 0.0)),
    (100.0, (0.0, 0.0, 1.0)),
    (300.0, (0.0, 0.0, 1.0)),
]


@pytest.mark.slow
@pytest.mark.parametrize(("stiffness", "direction"), [*RING_DOWN_CASES, (1000.0, (0, 0, 1))])
def test_hold_rings_down_with_the_default_damping(exo, stiffness, direction):
    """A 10 N hand push held 0.5 s then released at joint stiffness 30-1000 N·m/rad, the arm
    welded: the logarithmic decrement gives zeta 0.3-0.7 with the default damping ratio (0.5),
    more than the undamped hold's (which rings on beating modes; 0.07-0.25 measured)."""
    _, zeta = ring_down(_hold(exo, stiffness, direction, cuffs=False), direction)
    assert 0.3 <= zeta <= 0.7
    _, undamped = ring_down(_hold(exo, stiffness, direction, ratio=0.0, cuffs=False), direction)
    assert undamped < zeta


@pytest.mark.slow
@pytest.mark.parametrize(("stiffness", "direction"), CUFFED_RING_DOWN_CASES)
def test_cuffed_hold_rings_down_with_the_capped_damping(exo, stiffness, direction):
    """The same push with the compliant cuffs (default), the damping raised through the cuffs
    and capped: zeta 0.3-0.7 at 30, 100 and 300 N·m/rad, more than the undamped hold's."""
    _, zeta = ring_down(_hold(exo, stiffness, direction), direction)
    assert 0.3 <= zeta <= 0.7
    _, undamped = ring_down(_hold(exo, stiffness, direction, ratio=0.0), direction)
    assert undamped < zeta


def _spasm_peak(exo, elbow_stiffness, muscle_stiffness, dt, damping=True, cuffs=True):
    """Passive ROM (shoulder 3000 N·m/rad) with the 15 N·m elbow spasm of ``tests/
    test_rehab.py``; ``(peak elbow interaction torque [N·m], elbow deflection-stop ticks)``."""
    from exo_vsa.patients import CompositePatient, RelaxedArm, SpasmEvent, SpasmParams
    from exo_vsa.tasks import PassiveROMParams, PassiveROMTask

    spasm = SpasmParams(
        joint=3, onset=1.0, duration=0.8, torque=15.0, rise_time=0.05, stiffness=muscle_stiffness
    )
    patient = CompositePatient([RelaxedArm(), SpasmEvent(spasm)])
    stiffness = (3000.0, 3000.0, 3000.0, elbow_stiffness)  # [N·m/rad]
    task = PassiveROMTask(params=PassiveROMParams(joint_stiffness=stiffness))
    settings = SimSettings(
        dt=dt, control_period=1e-3, progress=False, rendered_damping=damping, cuffs=cuffs
    )
    log = simulate(exo, task, 2.2, patient=patient, settings=settings)
    during = (log.t >= 1.0) & (log.t <= 2.0)
    return float(np.abs(log.interaction_torque[during, 3]).max()), int(log.hard_stop[:, 3].sum())


@pytest.mark.slow
@pytest.mark.parametrize("dt", [1e-3, 2.5e-4])
@pytest.mark.parametrize(("cuffs", "bound"), [(False, 1.3), (True, 1.5)])
def test_damping_keeps_a_torque_source_spasm_off_the_stop(exo, dt, cuffs, bound):
    """15 N·m torque-source elbow spasm at 120 N·m/rad: with the default damping no
    deflection-stop contact and a peak within 1.3x of the spasm with the arm welded (measured
    17.1 N·m at 1 ms; without damping 173 N·m and 23 stop ticks), 1.5x with the cuffs (21.2 N·m
    with or without damping, 21.9 at 3000 N·m/rad: the forearm rings on the elbow cuff's
    72 N·m/rad, which no elbow impedance reaches, ``allocation.damping``; 19.0 N·m with three
    times the padding's damping)."""
    peak, stops = _spasm_peak(exo, 120.0, 0.0, dt, cuffs=cuffs)
    assert stops == 0
    assert peak < bound * 15.0


@pytest.mark.slow
@pytest.mark.parametrize("dt", [1e-3, 2.5e-4])
def test_a_compliant_elbow_meets_a_yielding_spasm_more_softly(exo, dt):
    """Yielding spasm (muscle 40 N·m/rad): the compliant elbows (40 and 120 N·m/rad) peak
    below the stiffest setting's (pivot 59 mm), all damped relative to the moving reference,
    with no deflection-stop contact (measured 4.6 / 6.4 / 7.7 N·m at 1 ms with the cuffs;
    13.1 vs 14.8 before them, arm welded; with the damping on the absolute rate a 40 N·m/rad
    elbow touched its stop)."""
    from exo_vsa.actuator import vsm
    from exo_vsa.allocation import AllocatorSettings

    rigid = float(vsm.stiffness(exo.actuator_params[3], AllocatorSettings().pivot_max))
    stiff, stiff_stops = _spasm_peak(exo, rigid, 40.0, dt)
    for elbow in (40.0, 120.0):  # [N·m/rad]
        compliant, stops = _spasm_peak(exo, elbow, 40.0, dt)
        assert compliant < stiff
        assert stops == 0
    assert stiff_stops == 0


@pytest.mark.slow
@pytest.mark.parametrize("dt", [1e-3, 2.5e-4])
def test_a_welded_compliant_elbow_stays_off_its_stop_under_a_yielding_spasm(exo, dt):
    """The yielding spasm with the arm welded, damped relative to the moving reference: a
    40 N·m/rad elbow no longer touches its deflection stop and peaks below the 120 N·m/rad
    one (measured 9.9 vs 12.5 N·m; damping the absolute rate: 65 N·m and 2 stop ticks at 1 ms,
    86 N·m and 5 at 0.25 ms)."""
    soft, stops = _spasm_peak(exo, 40.0, 40.0, dt, cuffs=False)
    firmer, _ = _spasm_peak(exo, 120.0, 40.0, dt, cuffs=False)
    assert stops == 0
    assert soft < firmer


class AbsoluteRate:
    """A task wrapper whose equilibrium rate is withheld: the damping acts on the absolute
    rate (the rendering before issue 12's relative damping)."""

    def __init__(self, task) -> None:
        self.task = task

    def __getattr__(self, name):  # noqa: ANN001, ANN204
        return getattr(self.task, name)

    def equilibrium_rate(self, t):  # noqa: ANN001, ANN201
        return None


@pytest.mark.slow
def test_damping_relative_to_the_reference_does_not_drag_a_stroke(exo):
    """Passive range of motion (4 s): damped relative to the reference's rate, the joints
    track as well as undamped (RMS within 5 %) and the rendered damping torque is under a
    quarter of what damping the absolute rate renders, which drags the stroke (measured 5.22
    vs 5.23 mrad undamped and 6.31 mrad absolute; flexion's rendered RMS 0.5 vs 8.9 N·m)."""
    from exo_vsa.tasks import PassiveROMTask

    def run(task, damping=True):
        settings = SimSettings(progress=False, rendered_damping=damping)
        return simulate(exo, task, 4.0, settings=settings)

    relative, absolute = run(PassiveROMTask()), run(AbsoluteRate(PassiveROMTask()))
    undamped = run(PassiveROMTask(), damping=False)
    rms = {
        name: log.metrics["tracking_rms_joint_rad"]
        for name, log in (("relative", relative), ("absolute", absolute), ("off", undamped))
    }
    assert rms["relative"] < 1.05 * rms["off"]
    assert rms["absolute"] > 1.05 * rms["off"]
    rendered = {
        name: float(np.sqrt(np.mean(log.rendered_torque**2)))
        for name, log in (("relative", relative), ("absolute", absolute))
    }
    assert rendered["relative"] < 0.25 * rendered["absolute"]


def _tunnel_push(exo, direction, force, physical_limit):
    """Hold the neutral posture under the tunnel's field (1000 N/m across, 20 along, the
    tangent of ``HapticTunnelTask``) and push; ``(stiffness [N/m], log)`` along ``direction``."""
    from exo_vsa.tasks.haptic_tunnel import tunnel_stiffness

    centre = exo.hand_position(exo.neutral())
    tangent = np.cross([0.0, 0.0, 1.0], centre)
    field = tunnel_stiffness(tangent, 1000.0, 20.0)

    def target_of(exo, gravity):
        return ImpedanceTarget(
            cartesian_stiffness=field, joint_torque=gravity, physical_limit=physical_limit
        )

    task = PushedHold(target_of, direction, force)
    log = simulate(exo, task, 2.5, settings=SimSettings(progress=False))
    return ring_down(log, direction, force)[0], log


def _tunnel_axes(exo):
    """The tunnel's orthonormal axes at the neutral posture: along the path (horizontal,
    tangential to the sphere about the shoulder), up, and horizontally radial."""
    centre = exo.hand_position(exo.neutral())
    along = np.cross([0.0, 0.0, 1.0], centre)
    along /= np.linalg.norm(along)
    up = np.array([0.0, 0.0, 1.0])
    return {"along": along, "up": up, "radial": np.cross(along, up)}


#: Small pushes [N] per tunnel axis: 0.3 N along (about 15 mm at 20 N/m), 3 N across (3 mm).
TUNNEL_PUSHES = {"along": 0.3, "up": 3.0, "radial": 3.0}
TUNNEL_TARGETS = {"along": 20.0, "up": 1000.0, "radial": 1000.0}  # [N/m]


@pytest.mark.slow
@pytest.mark.parametrize("axis", ["along", "up", "radial"])
def test_a_hybrid_tunnel_renders_its_field_along_and_across(exo, axis):
    """The tunnel at the neutral posture, small pushes along the path, up and radially: with
    the hybrid split (springs capped at 300 N/m, the rest stiffened or softened by the
    motors) the hand measures within 1.5x of the field (20 along, 1000 across), with no stop
    contact and the rendered torque under 6 N·m. Measured: 18 / 1141 / 1369 N/m; before the
    softening (stiffening only) 411 / 1010 / 2676, the springs alone 93 / 160 / 2299."""
    k, log = _tunnel_push(exo, _tunnel_axes(exo)[axis], TUNNEL_PUSHES[axis], 300.0)
    target = TUNNEL_TARGETS[axis]
    assert target / 1.5 < k < 1.5 * target
    assert log.metrics["hard_stop_ticks"] == 0
    assert np.abs(log.rendered_torque).max() < 6.0


@pytest.mark.slow
def test_the_tunnels_springs_alone_cannot_render_it(exo):
    """Without the hybrid split (springs alone) the hand is far too soft across the path
    (under half of 1000 N/m up) and too stiff along it (over twice 20 N/m): what the motors
    render in the hybrid field."""
    axes = _tunnel_axes(exo)
    up, _ = _tunnel_push(exo, axes["up"], TUNNEL_PUSHES["up"], None)
    along, _ = _tunnel_push(exo, axes["along"], TUNNEL_PUSHES["along"], None)
    assert up < 0.5 * 1000.0
    assert along > 2.0 * 20.0


@pytest.mark.slow
def test_hybrid_softening_keeps_the_springs_and_a_passive_total(exo):
    """The safety reason of the softening (``allocation.hybrid``): the springs under the
    tunnel's softened directions are what the allocator chose, never stiffer than the springs
    alone at the same load; the hand's rendered total (springs + active) is positive
    semi-definite on every logged tick."""
    axes = _tunnel_axes(exo)
    _, hybrid = _tunnel_push(exo, axes["radial"], TUNNEL_PUSHES["radial"], 300.0)
    _, springs = _tunnel_push(exo, axes["radial"], TUNNEL_PUSHES["radial"], None)
    radial = axes["radial"]
    physical = float(radial @ hybrid.cartesian_stiffness[-1] @ radial)
    alone = float(radial @ springs.cartesian_stiffness[-1] @ radial)
    assert physical <= 1.05 * alone
    total = hybrid.cartesian_stiffness + np.nan_to_num(hybrid.active_stiffness)
    rows = np.isfinite(hybrid.cartesian_stiffness).all(axis=(1, 2))
    assert np.linalg.eigvalsh(total[rows]).min() > -1e-6 * np.abs(total[rows]).max()


def test_stiffness_ellipse_plot_is_written(exo, tmp_path):
    """plot_stiffness_ellipses writes a PNG for a run with a Cartesian target (0.3 s of
    assist-reaching), and nothing for a run without one (transparent)."""
    from exo_vsa.report import plot_stiffness_ellipses
    from exo_vsa.tasks import AssistReachingTask, TransparentTask

    settings = SimSettings(progress=False)
    log = simulate(exo, AssistReachingTask(), 0.3, settings=settings)
    path = plot_stiffness_ellipses(log, tmp_path / "ellipses.png")
    assert path is not None and path.stat().st_size > 10_000
    plain = simulate(exo, TransparentTask(), 0.1, settings=settings)
    assert plot_stiffness_ellipses(plain, tmp_path / "none.png") is None
