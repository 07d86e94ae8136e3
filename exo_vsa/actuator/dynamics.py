"""Rigid-body dynamics of one DSO-VSA: two motors, the planetary DTM, the pivot and the spring.

State layout (4 Python floats, a list): ``[theta_pos, theta_pivot, rate_pos, rate_pivot]``
[rad, rad, rad/s, rad/s]: the internal gear (carrier) angle, the pivot gear's revolution angle
(``l_s = R0 (1 - cos theta_pivot)``) and their rates. The motor rotor angles follow from the
inverse DTM kinematics, ``phi_1 = n1 (theta_pos + (r/R) theta_pivot)``,
``phi_2 = n2 (theta_pos - theta_pivot)`` (:meth:`DSOVSA.motor_angles`).

Equations of motion (Lagrange, generalised coordinates ``(theta_pos, theta_pivot)``):
``M qdd = Q`` with ``M = J1 n1^2 [[1, rho], [rho, rho^2]] + J2 n2^2 [[1, -1], [-1, 1]]
+ diag(J_carrier, J_pivot)`` (rho = r/R), ``Q_pos = tau_r + tau_s - tau_link``,
``Q_pivot = rho tau_r - tau_s - friction_pivot + Q_spring``, ``tau_r = n1 tau_M1 - f_ring``,
``tau_s = n2 tau_M2 - f_sun`` (:func:`exo_vsa.actuator.dtm.generalized_torques`).

Pivot back-drive. The spring energy ``E = k(l_s) theta_tau^2 / 2`` depends on the pivot, so the
load pushes the pivot toward soft with ``Q_spring = -dE/dtheta_pivot
= -theta_tau^2 / 2 dk/dl_s R0 sin(theta_pivot)`` (:func:`exo_vsa.actuator.laws.pivot_force`):
5.9-7.8 N·m at the envelope between 30 and 50 mm, 3-4x the pivot's Coulomb friction. The
reference's "the spring force is normal to the pivot's travel" holds for the force, not for
this energy gradient (the lever ratio changes as the pivot moves): holding a stiffness under
load costs no work, but it needs a holding torque on the pivot.

Losses. Each motor's driver saturates at the continuous current and at its supply voltage
against the back-EMF (:func:`exo_vsa.actuator.laws.current_window`); each gear train passes
``gear_efficiency`` of the motor's torque while it drives (the loss ``(1 - eta) |k_t i|
tanh(omega/omega_s)`` opposes the rotor's motion, so it is a load-dependent friction, zero at
rest and the same fraction when back-driven); the ring and sun gears carry Coulomb + viscous
friction ``f_ring``, ``f_sun``. Backlash: the deflection path (internal gear, rack, output
gear shaft) has a clearance ``backlash``, modelled as a dead zone on the deflection (Nordin &
Gutman 2002): the spring sees ``dz(q_out - theta_pos)``.

Sign convention: ``tau_link`` is the torque the actuator applies to the output link [N·m],
``tau_link = -k(l_s) (q_out - theta_pos)`` (pulls the link toward ``theta_pos``), i.e. the
negative of the paper's spring torque ``tau = delta theta_tau``.

Rigid mode and the stiff end. The stiffness law diverges at ``l_s = l_t``; the model puts the
lever in series with a structural stiffness ``k_struct`` (gears, lever, bearings), so the
stiffness acting is ``k = delta k_struct / (delta + k_struct)``: equal to the law below ~40 mm
(0.3 % at 45 mm, 0.5 % at 50 mm), 39,000 N·m/rad at 59 mm, and ``k_struct`` at ``l_t`` (the
rigid mode: the lever locks the link to ``theta_pos`` through the structure). Pivot travel
ends at ``theta_pivot = 0`` and ``pi`` (0 and l_t) are stiff damped stops.

Deflection hard stop. The spring's travel (or the 30 deg stop) ends where the spring torque
reaches ``delta * max_deflection(l_s)``; beyond it a stiff, damped contact
(``stop_stiffness``, ``stop_damping``) adds to the spring and the event is reported.

Implementation: the spring and the derivative are the compiled
:func:`exo_vsa.actuator.kernels.spring` and :func:`~exo_vsa.actuator.kernels.plant_derivative`
(the simulator's bank calls the same functions); this class holds their constants.

Integrating it. The stiffest mode is the spring against the internal gear's reflected inertia
(and the link's inertia in a multi-joint simulator). RK4 is stable for ``omega h < 2.8`` and
accurate (< 0.1 % per cycle) for ``omega h < 0.5``, with
``omega^2 = k (1/M_pos + 1/J_link)``. :meth:`DSOVSA.step` substeps RK4 at
``h <= max_substep`` (0.5/omega_max with the output held, about 0.9 ms with the defaults,
:attr:`DSOVSA.max_substep`); a simulator coupling a link of inertia J should integrate at
``h <= 0.5 / sqrt((k_struct + stop_stiffness) (1/M_pos + 1/J))`` (:meth:`DSOVSA.stable_dt`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from exo_vsa.actuator import kernels as kn
from exo_vsa.actuator import laws
from exo_vsa.actuator.motor import MotorParams, m1_dt50, m2_ec60
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.actuator.records import LAW_DSO, mass_matrix, pack_actuator
from exo_vsa.exceptions import ParameterError
from exo_vsa.validation import check_finite_fields

State = list  # [theta_pos, theta_pivot, rate_pos, rate_pivot] floats


@dataclass(frozen=True)
class DynamicsParams:
    """Inertias, friction and contacts of one DSO-VSA beyond the static model (SI units).

    Attributes:
        motor_1: M1 (ring gear) parameters; default :func:`~exo_vsa.actuator.motor.m1_dt50`.
        motor_2: M2 (sun gear) parameters; default :func:`~exo_vsa.actuator.motor.m2_ec60`.
        carrier_inertia: Carrier + internal gear + lever assembly about the output axis
            [kg·m^2]; 1.24 kg without motors (Table I) at ~30 mm radius of gyration -> ~1e-3.
        pivot_inertia: Pivot gear + slider about the pivot gear axis [kg·m^2]; small (1e-5).
        structural_stiffness: Stiffness in series with the lever [N·m/rad]: gear mesh, rack and
            bearings of a compact 50 N·m train, 1e4-1e5 class; 1e5 taken (it is the rigid mode's
            stiffness).
        stop_stiffness: Deflection hard stop contact stiffness [N·m/rad]; the coil-bound spring
            or the 30 deg stop acts through the same structure: equal to structural_stiffness.
        stop_damping: Contact damping [N·m·s/rad] (coefficient of restitution ~0.5 against the
            internal gear's inertia).
        deflection_damping: Viscous damping of the deflection [N·m·s/rad] (rack, spring guides).
        damping_time: Stiffness-proportional (Rayleigh) damping ``damping_time * k`` of the
            deflection [s]: 1e-4 s gives the rigid mode ~2 % of critical damping (a typical
            structural figure) and is negligible on the soft spring.
        pivot_friction: Coulomb friction on the pivot gear [N·m]: the slider carries the spring
            preload normal to its travel (~0.1 friction x the spring preload at the
            pivot gear radius, ~2 N·m).
        pivot_viscous: Viscous friction on the pivot gear [N·m·s/rad].
        friction_speed: Smoothing rate [rad/s] of the pivot's Coulomb friction (tanh).
        travel_stiffness: Pivot travel end stops (theta_pivot = 0, pi) [N·m/rad].
        travel_damping: Their damping [N·m·s/rad].
        gear_efficiency: Power transmission ratio of each gear train (motor -> ring, motor ->
            sun) while driving [-]. Paper: 97.8 %. 1.0: lossless.
        ring_coulomb: Coulomb friction of the ring gear train at the ring [N·m]: ~1 % of the
            train's continuous torque (37.1 N·m), the no-load torque class of a spur +
            planetary stage. 0: off.
        ring_viscous: Its viscous friction [N·m·s/rad]: another ~1 % at the nominal speed
            (4.5 rad/s). 0: off.
        sun_coulomb: Coulomb friction of the sun gear train at the sun [N·m] (1 % of 18.6 N·m).
        sun_viscous: Its viscous friction [N·m·s/rad] (1 % at 4.5 rad/s).
        backlash: Total clearance of the deflection path [rad] (dead zone of half this width
            on the deflection). 0.05 deg (3 arcmin): a precision-class gear mesh, about half an
            encoder count; the paper names the clearance but gives no figure. 0: off.
    """

    motor_1: MotorParams = field(default_factory=m1_dt50)
    motor_2: MotorParams = field(default_factory=m2_ec60)
    carrier_inertia: float = 1.0e-3
    pivot_inertia: float = 1.0e-5
    structural_stiffness: float = 1.0e5
    stop_stiffness: float = 1.0e5
    stop_damping: float = 100.0
    deflection_damping: float = 0.05
    damping_time: float = 1.0e-4
    pivot_friction: float = 2.0
    pivot_viscous: float = 0.05
    friction_speed: float = 0.05
    travel_stiffness: float = 2.0e4
    travel_damping: float = 40.0
    gear_efficiency: float = 0.978
    ring_coulomb: float = 0.37
    ring_viscous: float = 0.08
    sun_coulomb: float = 0.19
    sun_viscous: float = 0.04
    backlash: float = math.radians(0.05)

    def __post_init__(self) -> None:
        check_finite_fields(
            self,
            minimum=0.0,
            names=[name for name in self.__dataclass_fields__ if not name.startswith("motor_")],
            positive=("carrier_inertia", "pivot_inertia", "structural_stiffness", "friction_speed"),
        )
        if not 0.0 < self.gear_efficiency <= 1.0:
            raise ParameterError("gear_efficiency", self.gear_efficiency, "a value in (0, 1]")

    def without_dissipation(self) -> DynamicsParams:
        """A copy with every friction and damping term zero (motors, gears, deflection,
        structure, hard stop, pivot): energy tests of the mechanism. The efficiency, backlash
        and voltage limits stay; :meth:`without_losses` removes them."""
        return replace(
            self,
            motor_1=replace(self.motor_1, viscous_friction=0.0, coulomb_friction=0.0),
            motor_2=replace(self.motor_2, viscous_friction=0.0, coulomb_friction=0.0),
            ring_coulomb=0.0,
            ring_viscous=0.0,
            sun_coulomb=0.0,
            sun_viscous=0.0,
            deflection_damping=0.0,
            damping_time=0.0,
            stop_damping=0.0,
            pivot_friction=0.0,
            pivot_viscous=0.0,
        )

    def without_losses(self) -> DynamicsParams:
        """A copy with issue 13's losses and limits switched off: lossless gears
        (``gear_efficiency = 1``), no gear friction, no backlash, drivers without a voltage
        limit (the motors' own friction and current limits stay)."""
        return replace(
            self,
            motor_1=replace(self.motor_1, supply_voltage=math.inf),
            motor_2=replace(self.motor_2, supply_voltage=math.inf),
            gear_efficiency=1.0,
            ring_coulomb=0.0,
            ring_viscous=0.0,
            sun_coulomb=0.0,
            sun_viscous=0.0,
            backlash=0.0,
        )


class DSOVSA:
    """One DSO-VSA: parameters, a state, its derivative and a convenience integrator.

    Args:
        params: Static parameters (geometry, springs); default the paper's prototype.
        dynamics: Inertias, friction, contacts; default :class:`DynamicsParams`.
        state: Initial state ``[theta_pos, theta_pivot, rate_pos, rate_pivot]``
            [rad, rad, rad/s, rad/s]; default all zero (pivot at 0: zero stiffness).

    Attributes:
        state: Current state (a list of 4 floats, see module docstring).
        max_substep: Largest RK4 substep :meth:`step` uses [s].
        law: Spring law (``records.LAW_DSO``; the coupled baseline overrides it).
        constants: The :data:`~exo_vsa.actuator.records.ACTUATOR` record the kernels read.
    """

    law = LAW_DSO

    def __init__(
        self,
        params: DSOVSAParams | None = None,
        dynamics: DynamicsParams | None = None,
        state: list[float] | None = None,
    ) -> None:
        self.params = params or DSOVSAParams()
        self.dynamics = dynamics or DynamicsParams()
        d = self.dynamics
        self.state = [0.0, 0.0, 0.0, 0.0] if state is None else [float(x) for x in state]
        if len(self.state) != 4 or not all(math.isfinite(x) for x in self.state):
            raise ParameterError("state", state, "4 finite floats")
        #: Mass matrix of (theta_pos, theta_pivot) [kg·m^2].
        self.mass_matrix = mass_matrix(self.params, d)
        self.constants = pack_actuator(self.params, d, law=self.law)
        (a, b), (_, c) = self.mass_matrix
        det = a * c - b * b
        omega_max = math.sqrt((d.structural_stiffness + d.stop_stiffness) * c / det)
        omega_max = max(omega_max, math.sqrt(d.travel_stiffness * a / det))
        self.max_substep = 0.5 / omega_max

    # ---------------------------------------------------------------- accessors (floats only)
    def pivot(self, state: list[float]) -> float:
        """Pivot position l_s [m] of a state (travel clamped to [0, l_t])."""
        return float(laws.pivot_of_angle(self.constants, state[1]))

    def stiffness(self, state: list[float]) -> float:
        """Stiffness acting on the link [N·m/rad]: the law in series with the structure."""
        return float(laws.series_stiffness(self.constants, self.pivot(state)))

    def theta_pos(self, state: list[float]) -> float:
        """Internal gear angle theta_pos [rad]."""
        return state[0]

    def motor_angles(self, state: list[float]) -> tuple[float, float]:
        """Motor rotor angles ``(phi_1, phi_2)`` [rad] of a state (inverse DTM kinematics)."""
        p = self.params
        rho = p.sun_radius / p.ring_radius
        return (p.ratio_ring * (state[0] + rho * state[1]), p.ratio_sun * (state[0] - state[1]))

    def motor_rates(self, state: list[float]) -> tuple[float, float]:
        """Motor rotor rates ``(omega_1, omega_2)`` [rad/s] of a state."""
        p = self.params
        rho = p.sun_radius / p.ring_radius
        return (p.ratio_ring * (state[2] + rho * state[3]), p.ratio_sun * (state[2] - state[3]))

    # ---------------------------------------------------------------------- spring and contact
    def spring_torque(self, state: list[float], q_out: float, v_out: float) -> float:
        """Torque the actuator applies to the output link [N·m] (spring, damping, hard stop).

        Args:
            state: Actuator state (module docstring).
            q_out: Output link angle [rad].
            v_out: Output link rate [rad/s].
        """
        return float(kn.spring(self.constants, state[0], state[1], state[2], q_out, v_out)[0])

    def spring_gradient(self, state: list[float], q_out: float) -> tuple[float, float]:
        """``(-d tau_link / d q_out, -d tau_link / d v_out)`` [N·m/rad, N·m·s/rad] at a state.

        The total stiffness and damping the link feels (spring, structure, hard stop if
        engaged): what a linearly implicit integrator needs to treat the stiff coupling
        implicitly (e.g. ``(J + h c + h^2 k) dv = h (tau + ...)`` per joint).
        """
        a = self.constants
        _, _, contact, stiffness = kn.spring(a, state[0], state[1], state[2], q_out, 0.0)
        total, damping = kn.spring_gradient(a, stiffness, contact)
        return float(total), float(damping)

    def in_contact(self, state: list[float], q_out: float) -> bool:
        """Whether the deflection is beyond the hard stop at this state [-]."""
        return bool(kn.spring(self.constants, state[0], state[1], state[2], q_out, 0.0)[2])

    # ------------------------------------------------------------------------------ dynamics
    def derivative(
        self, state: list[float], current_1: float, current_2: float, q_out: float, v_out: float
    ) -> tuple[tuple[float, float, float, float], float, bool]:
        """Continuous-time state derivative (:func:`kernels.plant_derivative`).

        Args:
            state: ``[theta_pos, theta_pivot, rate_pos, rate_pivot]`` [rad, rad, rad/s, rad/s].
            current_1: M1 current command [A] (the driver saturates it).
            current_2: M2 current command [A].
            q_out: Output link angle [rad].
            v_out: Output link rate [rad/s].

        Returns:
            ``(state_dot, torque_on_link, contact)``: the derivative (4 floats), the torque the
            actuator applies to the link [N·m] and whether the deflection hard stop is engaged.
        """
        rates, torque, contact, _, _ = self.derivative_and_gradient(
            state, current_1, current_2, q_out, v_out
        )
        return rates, torque, contact

    def derivative_and_gradient(
        self, state: list[float], current_1: float, current_2: float, q_out: float, v_out: float
    ) -> tuple[tuple[float, float, float, float], float, bool, float, float]:
        """:meth:`derivative` and :meth:`spring_gradient` in one call (the same values).

        Args:
            state, current_1, current_2, q_out, v_out: As :meth:`derivative`.

        Returns:
            ``(state_dot, torque_on_link, contact, stiffness, damping)``: :meth:`derivative`'s
            three values, then ``-d tau_link / d q_out`` [N·m/rad] and ``-d tau_link / d v_out``
            [N·m·s/rad] as :meth:`spring_gradient` returns them.
        """
        theta_pos, angle, rate_pos, rate_pivot = state
        acc_pos, acc_pivot, torque, contact, stiffness, damping = kn.plant_derivative(
            self.constants,
            float(theta_pos),
            float(angle),
            float(rate_pos),
            float(rate_pivot),
            float(current_1),
            float(current_2),
            float(q_out),
            float(v_out),
        )
        return (rate_pos, rate_pivot, acc_pos, acc_pivot), torque, contact, stiffness, damping

    def step(
        self, dt: float, current_1: float, current_2: float, q_out: float, v_out: float = 0.0
    ) -> tuple[float, bool]:
        """Advance :attr:`state` by ``dt`` [s] with currents [A] held and the link at
        ``q_out + v_out t`` [rad] (RK4, substeps of at most :attr:`max_substep`).

        Returns:
            ``(torque_on_link, contact)`` at the end of the step [N·m], [-].

        Raises:
            ParameterError: If ``dt`` is not a positive finite number.
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ParameterError("dt", dt, "a finite value > 0 s")
        count = max(1, math.ceil(dt / self.max_substep - 1e-9))
        h = dt / count
        s = self.state
        q = q_out
        f = self.derivative
        for _ in range(count):
            k1 = f(s, current_1, current_2, q, v_out)[0]
            s2 = [s[i] + 0.5 * h * k1[i] for i in range(4)]
            k2 = f(s2, current_1, current_2, q + 0.5 * h * v_out, v_out)[0]
            s3 = [s[i] + 0.5 * h * k2[i] for i in range(4)]
            k3 = f(s3, current_1, current_2, q + 0.5 * h * v_out, v_out)[0]
            s4 = [s[i] + h * k3[i] for i in range(4)]
            k4 = f(s4, current_1, current_2, q + h * v_out, v_out)[0]
            s = [s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in range(4)]
            q += h * v_out
        self.state = s
        torque, _, contact, _ = kn.spring(self.constants, s[0], s[1], s[2], q, v_out)
        return float(torque), bool(contact)

    def stable_dt(self, link_inertia: float) -> float:
        """Largest accurate step [s] for an integrator that also carries a link of inertia
        ``link_inertia`` [kg·m^2] (RK4, ``omega h = 0.5`` at the stiffest contact)."""
        d = self.dynamics
        a, _ = self.mass_matrix[0]
        omega = math.sqrt(
            (d.structural_stiffness + d.stop_stiffness) * (1.0 / a + 1.0 / link_inertia)
        )
        return min(self.max_substep, 0.5 / omega)


def series_stiffness(params: DSOVSAParams, dynamics: DynamicsParams, pivot: float) -> float:
    """Stiffness acting on the link [N·m/rad] at a pivot [m] in [0, l_t]: the stiffness law
    in series with ``structural_stiffness`` (finite at the rigid end). Floats only.

    Raises:
        ParameterError: If ``pivot`` is NaN or outside [0, l_t].
    """
    if not 0.0 <= pivot <= params.stroke:
        raise ParameterError("pivot", pivot, f"a value in [0, {params.stroke!r}] m")
    return float(laws.series_stiffness(pack_actuator(params, dynamics), pivot))
