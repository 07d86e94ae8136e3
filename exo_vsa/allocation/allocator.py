"""The OSQP impedance allocator: task-space impedance goals -> per-joint stiffness and torque.

Built once with a fixed sparsity pattern; each tick assembles the QP's values in the compiled
:func:`exo_vsa.allocation.kernel.fill`, hands them to the OSQP adapter
(:class:`~exo_vsa.allocation.osqp_solver.OSQPSolver`, warm-started from the previous solution)
and turns the solution into the command with :func:`exo_vsa.allocation.kernel.record`. On any
failure (status not ``solved``, NaN, time limit) the tick returns the documented safe command
and the next tick cold-starts; :meth:`ImpedanceAllocator.solve` never raises once its inputs
passed validation.

Safe command (``Allocation.fallback = True``): hold the last feasible compliance (always inside
the rate limit) and command the demanded torque limited to the true envelope at that stiffness
(the cut is reported in ``torque_cut``).

Load-dependent term. The conservative congruence transform says that under a load wrench F the
joint stiffness seen at the frame is ``J^T K J + (dJ^T/dq) F``. The allocator uses the unloaded
map (the geometric term is omitted); :func:`loaded_cartesian_stiffness` computes the loaded one
with Pinocchio so the omission can be measured: on the default exoskeleton at
q = (0.3, 0.5, 0.2, 1.0) rad with 200 N·m/rad joints, a 10 N (20 N) downward hand load changes
the Cartesian stiffness by 0.54 % (1.08 %) in Frobenius norm, linearly in the load
(``tests/test_allocator.py``).

What the metric does with unreachable targets. Four joints cannot realise every 3x3 stiffness.
The relative (weighted) compliance match penalises a direction that is too soft without bound
but one that is too stiff by at most 1, so an unreachable target is met by making some direction
stiffer, not softer, than asked: on the default exoskeleton at the neutral posture an isotropic
500 N/m target gives eigenvalues of about (465, 500, 5650) N/m, the stiff one roughly along the
shoulder-to-hand line, which only the elbow can make compliant. ``Allocation`` reports the
achieved stiffness so a task can see the miss.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from exo_vsa._numba import records
from exo_vsa.actuator import laws
from exo_vsa.actuator.records import ACTUATOR, pack_actuator
from exo_vsa.allocation import kernel
from exo_vsa.allocation.hybrid import active_part, physical_part, stiffening_part
from exo_vsa.allocation.osqp_solver import INFINITY, OSQPSolver, Solution
from exo_vsa.allocation.problem import (
    ROWS_PER_JOINT,
    TORQUE_PRIORITY,
    AllocationProblem,
    dense_problem,
    layout,
)
from exo_vsa.allocation.records import (
    SOLVE_RESULT,
    command_dtype,
    compliance_block,
    pack_joints,
    pack_qp,
    pack_settings,
)
from exo_vsa.allocation.target import ImpedanceTarget
from exo_vsa.exceptions import FrameNotFound, ParameterError
from exo_vsa.validation import check_finite_fields

if TYPE_CHECKING:
    from exo_vsa.robot import ExoModel

_isfinite = math.isfinite
#: Hand offset [m] whose active torque (``J^T K_a`` times it) the envelope keeps free on top
#: of the demand in a hybrid field: the springs are kept stiff enough that their envelope
#: also holds what the motors render for a 1 cm offset (a series-elastic drive passes every
#: motor torque through the spring).
ACTIVE_RANGE = 0.01
TORQUE_CUT_TOLERANCE = kernel.TORQUE_CUT_TOLERANCE
#: The arrays of an :class:`Allocation` read from the command record (flags as bool).
_COMMAND_ARRAYS = ("stiffness", "compliance", "torque", "pivot", "torque_demand")
_COMMAND_FLAGS = ("torque_cut", "envelope_corrected", "rate_limited")
#: OSQP's data vectors in the order :meth:`OSQPSolver.solve` takes them.
_QP_VECTORS = ("px", "q", "ax", "l", "u")


@dataclass(frozen=True)
class AllocatorSettings:
    """Allocator parameters (SI).

    Attributes:
        pivot_min: Softest pivot allowed [m]; stiffness_min = stiffness(pivot_min). Default 3 mm:
            "the stiffness at a few mm of pivot travel" (reference section 8), 0.051 N·m/rad
            for the prototype.
        pivot_max: Stiffest pivot allowed [m]; stiffness_max = stiffness(pivot_max). Default
            59 mm: about 1,100 N·m/deg (reference section 8), short of the rigid end.
        period: Time between two solves [s]; turns the pivot rate limit into per-solve bounds.
            Default 10 ms (100 Hz), the simulator's ``allocator_rate``.
        rate_limit: Apply the pivot rate limit (documented off-switch for tests/offline use).
        pivot_rate: Pivot speed limit [m/s]; ``None`` = stroke / stiffness_variation_time
            (0.06 m / 0.82 s = 0.073 m/s, paper Table I).
        softness_weight: Weight of the preference for compliance [-] (see ``problem``): free
            joints soften by up to ``softness_weight / (2 proximal_weight * 0.1)`` (a factor 1.5
            to 2) per solve, within the rate limit. Default 0: the target's nominal pull
            (``ImpedanceTarget.nominal_weight``) decides free joints, toward the softest
            stiffness that holds their torque, without depending on the history.
        proximal_weight: Weight of the proximal term in relative compliance [-] (``problem``).
            Each joint's weight is multiplied by its ``proximal_gain`` (Levenberg-Marquardt
            style): x4 whenever the joint's step reverses its direction, back toward 1 (x0.8 a
            solve) otherwise, at most :data:`PROXIMAL_GAIN_MAX`. Without it the elbow's
            stiffness ran a two-solve limit cycle between its rate bounds (x1.1 each way at
            ``q = (0.3, 0.5, 0.2, 1.0)``), so the softest and the stiffest starts ended 11 %
            apart; the gain does not move the fixed point, only damps the way there.
        symmetric_weight: Weight of the stiffness-relative match [-] (``problem``): 1 (default)
            weighs too stiff and too soft alike (an unreachable target is missed in both
            directions, in log terms: the sum of the two errors is ``2 sum (ln lambda)^2`` to
            second order); 0 is the reference's compliance-relative form, which sends every
            miss to the stiff side (``tests/test_allocator.py`` measures both).
        envelope_use: Fraction of the torque envelope (spring travel, deflection stop, nominal
            torque) the commanded torque may use [-]; the rest is headroom for the deflection the
            impedance itself causes (``k (q_eq - q)``) and for disturbances. Default 0.8.
        envelope_margin: Relative shrink of the tangent envelope rows absorbing OSQP's
            tolerance, so solved torques lie strictly inside [-].
        eps: OSQP absolute and relative tolerance [-].
        max_iter: OSQP iteration limit.
        time_limit: OSQP wall-time limit per solve [s], or None (default): a wall-clock limit
            makes results depend on the machine's load (a simulation would not be
            reproducible); ``max_iter`` bounds the work deterministically.
        initial_pivot: Pivot the allocator assumes before its first solve [m]. Default 45 mm,
            the simulator's ``SimSettings.initial_pivot`` (165 N·m/rad).
    """

    pivot_min: float = 0.003
    pivot_max: float = 0.059
    period: float = 0.010
    rate_limit: bool = True
    pivot_rate: float | None = None
    softness_weight: float = 0.0
    proximal_weight: float = 1e-2
    symmetric_weight: float = 1.0
    envelope_use: float = 0.8
    envelope_margin: float = 1e-3
    eps: float = 1e-5
    max_iter: int = 4000
    time_limit: float | None = None
    initial_pivot: float = 0.045

    def __post_init__(self) -> None:
        positive = ("pivot_min", "pivot_max", "period", "eps", "initial_pivot")
        check_finite_fields(self, names=positive, positive=positive)
        if self.pivot_min >= self.pivot_max:
            raise ParameterError("pivot_min", self.pivot_min, f"< pivot_max = {self.pivot_max}")
        for name in ("pivot_rate", "time_limit"):
            value = getattr(self, name)
            if value is not None and not (_isfinite(value) and value > 0.0):
                raise ParameterError(name, value, "None or a finite value > 0")
        weights = ("softness_weight", "proximal_weight", "envelope_margin", "symmetric_weight")
        check_finite_fields(self, 0.0, names=weights)
        if self.envelope_margin >= 0.5:
            raise ParameterError("envelope_margin", self.envelope_margin, "a value in [0, 0.5)")
        if not 0.0 < self.envelope_use <= 1.0:
            raise ParameterError("envelope_use", self.envelope_use, "a value in (0, 1]")
        if self.max_iter < 1:
            raise ParameterError("max_iter", self.max_iter, "an integer >= 1")

    @property
    def shrink(self) -> float:
        """Fraction of the envelope the QP's rows allow [-]: ``envelope_use (1 - margin)``."""
        return self.envelope_use * (1.0 - self.envelope_margin)

    def osqp_settings(self) -> dict[str, Any]:
        """The OSQP settings these allocator settings imply."""
        settings: dict[str, Any] = {
            "verbose": False,
            "eps_abs": self.eps,
            "eps_rel": self.eps,
            "max_iter": self.max_iter,
            "polishing": False,
            "warm_starting": True,
        }
        if self.time_limit is not None:
            settings["time_limit"] = self.time_limit
        return settings


@dataclass(frozen=True)
class Allocation:
    """One tick's command and what it cost.

    Attributes:
        stiffness: Joint stiffness command [N·m/rad] (n,).
        compliance: 1/stiffness [rad/(N·m)] (n,).
        torque: Joint torque command [N·m] (n,), torque applied to the link.
        pivot: Pivot position giving ``stiffness`` [m] (n,).
        torque_demand: The torque that was asked for [N·m] (n,).
        cartesian_stiffness: Achieved (unloaded) Cartesian stiffness
            ``(J diag(c) J^T)^-1`` [N/m] (3, 3); eigenvalues of the compliance below 1e-12 of
            the largest are floored there (``singular`` is then True).
        cartesian_compliance: ``J diag(c) J^T`` [m/N] (3, 3).
        status: OSQP status name (``"solved"``, ...) or ``"error: ..."`` (OSQP raised or
            refused the data; see :class:`~exo_vsa.allocation.osqp_solver.Solution`).
        iterations: OSQP iterations.
        solve_time: Wall time of the whole ``solve`` call [s].
        osqp_time: OSQP's update and solve [s] (its set-up included on the first call, both
            attempts when a stop at the iteration limit was refreshed): OSQP's own timers
            when the solve ran on its C API (the default), the adapter's wall time through
            the binding.
        objective: Objective value [-].
        fallback: The safe command was used (solver failure).
        torque_cut: Per joint: the torque differs from its demand (infeasible demand).
        envelope_corrected: Per joint: the solved torque lay outside the true envelope and was
            brought back onto it (should not happen; reported if it does).
        rate_limited: Per joint: the compliance sits on a rate-limit bound.
        singular: The achieved Cartesian compliance is (near) singular.
        active_stiffness: Hand stiffness the motors render actively [N/m] (3, 3), ``K_d - K_x``
            (symmetric, indefinite: stiffening and softening): zeros unless the target has a
            ``physical_limit`` (:mod:`exo_vsa.allocation.hybrid`).
    """

    stiffness: np.ndarray
    compliance: np.ndarray
    torque: np.ndarray
    pivot: np.ndarray
    torque_demand: np.ndarray
    cartesian_stiffness: np.ndarray
    cartesian_compliance: np.ndarray
    status: str
    iterations: int
    solve_time: float
    osqp_time: float
    objective: float
    fallback: bool
    torque_cut: np.ndarray
    envelope_corrected: np.ndarray
    rate_limited: np.ndarray
    singular: bool
    active_stiffness: np.ndarray

    @property
    def cut(self) -> bool:
        """Whether any demand was cut (torque cut or envelope correction)."""
        return bool(self.torque_cut.any() or self.envelope_corrected.any())


class ImpedanceAllocator:
    """Chooses every joint's stiffness and torque for an impedance target, with OSQP.

    The QP of :mod:`exo_vsa.allocation.problem` has a fixed sparsity pattern; each
    :meth:`solve` assembles its values into preallocated buffers (:func:`kernel.fill`, the only
    assembly; :meth:`build` returns the same buffers as dense matrices for inspection) and
    solves it through :class:`~exo_vsa.allocation.osqp_solver.OSQPSolver`.

    Args:
        exo: The exoskeleton (``model``, ``actuator_params``, ``v_indices``, ``hand_frame``).
        settings: Allocator parameters.
        osqp_settings: Extra OSQP settings (override the defaults of ``settings``).

    Attributes:
        actuators: The actuators' constants, one ``ACTUATOR`` record per joint.
        joints: Per-joint allocator data, one ``JOINT`` record per joint.
        solver: The OSQP adapter.
        solution: The last solve's :class:`~exo_vsa.allocation.osqp_solver.Solution` (or None).
        compliance: The last command's compliance [rad/(N·m)] (n,): the next scale.
        failures: Solves that returned the safe command since the last :meth:`reset`.
    """

    def __init__(
        self,
        exo: ExoModel,
        settings: AllocatorSettings | None = None,
        **osqp_settings: Any,
    ) -> None:
        self.settings = settings = settings or AllocatorSettings()
        self.model = exo.model
        self.data = exo.model.createData()
        self.v_indices = np.array(exo.v_indices, dtype=int)
        self.params = tuple(exo.actuator_params)
        self.n = n = len(self.params)
        if self.v_indices.shape != (n,):
            raise ParameterError("v_indices", exo.v_indices, f"{n} indices, one per actuator")
        self._all_columns = bool(np.array_equal(self.v_indices, np.arange(self.model.nv)))
        self.hand_frame = exo.hand_frame
        self._frames: dict[str | None, int] = {None: self.frame_id(exo.hand_frame)}
        self.layout = layout(n)
        self.actuators = records(ACTUATOR, n)
        for i, params in enumerate(self.params):
            pack_actuator(params, out=self.actuators[i])
        self.joints = pack_joints(self.params, self.actuators, settings, self.layout)
        self._settings = pack_settings(settings)  # one record (an array: see kernel)
        self._s = self._settings[0]  # the same record, for Python's reads and writes
        self._qp_array = pack_qp(self.layout, settings)
        self._views = {name: self._qp_array[name][0] for name in self._qp_array.dtype.names}
        self._vectors = tuple(self._views[name] for name in _QP_VECTORS)
        lay = self.layout
        self.solver = OSQPSolver(
            (lay.p_rows, lay.p_columns),
            (lay.a_rows, lay.a_columns),
            (2 * n, ROWS_PER_JOINT * n),
            **{**settings.osqp_settings(), **osqp_settings},
        )
        self.solution: Solution | None = None
        self._target: ImpedanceTarget | None = None
        self._last: Allocation | None = None
        self._envelope = np.zeros(n)  # true envelope at the last command [N·m]
        self._no_wrench, self._no_torque, self._no_x = np.zeros(6), np.zeros(n), np.zeros(2 * n)
        self._no_active = np.zeros((3, 3))
        self._result = np.zeros(1, dtype=SOLVE_RESULT)  # kernel.solve's outcome
        self._strokes = self.actuators["stroke"].tolist()  # [m]
        self._no_active.setflags(write=False)  # shared by every all-physical allocation
        self._physical: tuple[ImpedanceTarget, ImpedanceTarget] | None = None
        self.reset()

    # -- state --------------------------------------------------------------------------------
    def reset(self, stiffness: np.ndarray | None = None) -> None:
        """Forget the previous solution; assume ``stiffness`` [N·m/rad] (default: initial pivot)."""
        if stiffness is None:
            pivot = self.settings.initial_pivot
            compliance = np.array([laws.compliance(a, pivot) for a in self.actuators])
        else:
            stiffness = np.array(stiffness, dtype=float)
            if stiffness.shape != (self.n,) or not (np.isfinite(stiffness) & (stiffness > 0)).all():
                raise ParameterError("stiffness", stiffness, f"({self.n},) finite values > 0")
            compliance = 1.0 / stiffness
        self.compliance = compliance
        self.joints["proximal_gain"] = 1.0
        self.joints["last_step"] = 0.0
        self.solver.discard_warm_start()
        self.failures = 0

    def torque_limit(self, allocation: Allocation) -> np.ndarray:
        """Torque magnitude [N·m] each joint may be commanded at ``allocation``'s stiffness:
        ``envelope_use`` times the true envelope (the bound the QP itself respects)."""
        if allocation is self._last:  # the envelope the solve just checked against
            return self.settings.envelope_use * self._envelope
        envelope = [
            laws.torque_envelope(a, 1.0 / c)
            for a, c in zip(self.actuators, allocation.compliance.tolist(), strict=True)
        ]
        return self.settings.envelope_use * np.array(envelope)

    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of ``name``; raises :class:`FrameNotFound`."""
        if not self.model.existFrame(name):
            raise FrameNotFound(name, [frame.name for frame in self.model.frames])
        return int(self.model.getFrameId(name))

    # -- problem ------------------------------------------------------------------------------
    def jacobian(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """World-aligned frame Jacobian (6, n) of the actuated joints at ``q`` [m/rad, -]."""
        if frame not in self._frames:
            self._frames[frame] = self.frame_id(frame)  # type: ignore[arg-type]
        full = pin.computeFrameJacobian(
            self.model, self.data, q, self._frames[frame], pin.LOCAL_WORLD_ALIGNED
        )
        return full if self._all_columns else full[:, self.v_indices]

    def compliance_bounds(self) -> np.ndarray:
        """(n, 2) compliance box for the next solve [rad/(N·m)]: range and rate limit
        (:func:`exo_vsa.allocation.kernel.compliance_box`)."""
        bounds = np.empty((self.n, 2))
        kernel.compliance_boxes(
            self.joints, self.actuators, self._settings, self.compliance, bounds
        )
        return bounds

    def build(self, q: np.ndarray, target: ImpedanceTarget) -> AllocationProblem:
        """This tick's QP, dense: the buffers OSQP would be given (for inspection)."""
        self._check(q, target)
        self._fill(self.jacobian(q, target.frame), target)
        return dense_problem(
            self.layout,
            self._qp_array[0],
            self.joints,
            self.actuators["nominal_torque"],
            float(self._s["constant"]),
            INFINITY,
        )

    def _check(self, q: np.ndarray, target: ImpedanceTarget) -> None:
        q = np.asarray(q)
        if q.shape != (self.model.nq,):
            raise ParameterError("q", q.shape, f"shape ({self.model.nq},) [rad]")
        values = q.tolist()
        if not all(map(_isfinite, values)):
            raise ParameterError("q", values, "finite joint angles [rad]")
        if not isinstance(target, ImpedanceTarget):
            raise ParameterError("target", type(target).__name__, "an ImpedanceTarget")
        target.check_size(self.n)
        if target.frame is not None and target.frame not in self._frames:
            self._frames[target.frame] = self.frame_id(target.frame)

    def _load_target(self, target: ImpedanceTarget) -> None:
        """Per-target settings (rewritten only when the target object changes)."""
        s = self._s
        s["cartesian_weight"] = target.cartesian_weight
        constant = target.cartesian_weight * target.rank
        s["joint_target"] = target.joint_stiffness is not None
        if target.joint_stiffness is not None:
            weight = np.broadcast_to(np.asarray(target.joint_stiffness_weight, float), (self.n,))
            self.joints["joint_weight"] = weight
            self.joints["joint_stiffness"] = target.joint_stiffness
            constant += float(np.sum(weight))
        s["target_constant"] = constant
        s["nominal_weight"] = target.nominal_weight
        if target.nominal_stiffness is None:
            self.joints["nominal_given"] = 0.0
        else:
            self.joints["nominal_given"] = 1.0 / target.nominal_stiffness
        w_tau = target.torque_weight * TORQUE_PRIORITY
        if w_tau != s["torque_weight"]:  # the torque weight rarely changes between targets
            s["torque_weight"] = w_tau
            self._views["px"][compliance_block(self.n) :] = 2.0 * w_tau
        swivel = target.swivel_stiffness
        on = swivel is not None and target.swivel_weight != 0.0 and self.n == 4 and target.rank >= 3
        s["swivel_target"] = swivel if on else 0.0
        s["swivel_gain"] = target.swivel_weight
        if self.settings.symmetric_weight > 0.0:
            kernel.projector(target.sqrt_stiffness, self._views["projector"])
        self._target = target

    def _fill(self, jacobian: np.ndarray, target: ImpedanceTarget) -> None:
        """Assemble this tick's QP into the buffers (:func:`kernel.fill`), linearised at
        ``self.compliance`` (the measured pivots if the caller gave them, else the last
        command)."""
        kernel.fill(*self._fill_inputs(jacobian, target))

    def _fill_inputs(self, jacobian: np.ndarray, target: ImpedanceTarget) -> tuple[Any, ...]:
        """:func:`kernel.fill`'s arguments for ``target`` (loaded if new), linearised at
        ``self.compliance`` (also the leading arguments of :func:`kernel.solve`)."""
        if target is not self._target:
            self._load_target(target)
        self.joints["scale"] = self.compliance
        return (
            self.joints,
            self.actuators,
            self._settings,
            self._qp_array,
            target.sqrt_stiffness,
            jacobian,
            self._no_wrench if target.wrench is None else target.wrench,
            self._no_torque if target.joint_torque is None else target.joint_torque,
        )

    def linearise_at(self, pivot: np.ndarray) -> None:
        """Linearise the next solve (and its rate and envelope bounds) at measured pivots [m]
        (n,), e.g. from the actuators' pivot encoders, instead of the last command.

        Raises:
            ParameterError: Wrong shape, or a pivot outside (0, stroke).
        """
        values = np.asarray(pivot, dtype=float)
        if values.shape != (self.n,) or not all(
            0.0 < p < stroke for p, stroke in zip(values.tolist(), self._strokes, strict=True)
        ):
            raise ParameterError("pivot", pivot, f"({self.n},) pivots in (0, stroke) [m]")
        self.compliance = np.empty(self.n)
        kernel.compliances(self.actuators, values, self.compliance)

    # -- solve --------------------------------------------------------------------------------
    def solve(
        self, q: np.ndarray, target: ImpedanceTarget, pivot: np.ndarray | None = None
    ) -> Allocation:
        """Allocate stiffness and torque for ``target`` at configuration ``q`` [rad].

        Args:
            q: Configuration [rad].
            target: The impedance target.
            pivot: The actuators' measured pivots [m] (n,), or None: linearise at them
                (:meth:`linearise_at`) rather than at the last command.

        Raises:
            ParameterError: Before OSQP is called, for a wrongly shaped or non-finite ``q``, a
                per-joint array of the wrong size or an unknown frame. Solver failures never
                raise: they return the safe command (``fallback``).
        """
        start = time.perf_counter()
        self._check(q, target)
        if pivot is not None:
            self.linearise_at(pivot)
        physical = self._physical_target(target)
        jacobian = self.jacobian(q, target.frame)
        engine, setup_time, refused = self.solver.compiled_engine(self._vectors), 0.0, None
        if engine is None and self.solver.compiles and not self.solver.ready:
            self._fill(jacobian, physical)  # the first solve: OSQP is set up on its data
            setup_time, refused = self.solver.set_up(*self._vectors)
            engine = self.solver.compiled_engine(self._vectors)
        if refused is not None:  # OSQP refused the set-up: a failure, as data
            self.solution = refused
            allocation = self._command(jacobian, refused, start, 0.0)
        elif engine is not None:
            allocation = self._solve_compiled(engine, jacobian, physical, start, setup_time)
        else:  # through the adapter: the binding, or the JIT off
            self._fill(jacobian, physical)
            osqp_start = time.perf_counter()
            solution = self.solver.solve(*self._vectors)
            osqp_time = time.perf_counter() - osqp_start
            self.solution = solution
            allocation = self._command(jacobian, solution, start, osqp_time)
        if physical is not target:
            active = active_part(target.cartesian_stiffness, allocation.cartesian_stiffness)
            allocation.__dict__["active_stiffness"] = active
            # the next solve keeps the active torque of an ACTIVE_RANGE hand offset free
            rows = jacobian[:3].T @ active
            self.joints["headroom"] = ACTIVE_RANGE * np.sqrt(np.sum(rows * rows, axis=1))
            # the springs at least as stiff as the stiffening they carry (softening is passive)
            stiffening = jacobian[:3].T @ stiffening_part(active)
            self.joints["stiffness_floor"] = np.einsum("ki,ki->i", stiffening.T, jacobian[:3])
        else:
            self.joints["headroom"] = 0.0
            self.joints["stiffness_floor"] = 0.0
        return allocation

    def _physical_target(self, target: ImpedanceTarget) -> ImpedanceTarget:
        """The target the springs are asked for: ``target`` itself, or for a hybrid field its
        eigenvalues capped at ``physical_limit`` (:func:`~exo_vsa.allocation.hybrid.
        physical_part`; cached per target object)."""
        if target.physical_limit is None:
            return target
        cached = self._physical
        if cached is None or cached[0] is not target:
            capped = physical_part(target.cartesian_stiffness, target.physical_limit)
            cached = (target, replace(target, cartesian_stiffness=capped, physical_limit=None))
            self._physical = cached
        return cached[1]

    def _solve_compiled(
        self,
        engine: Any,
        jacobian: np.ndarray,
        target: ImpedanceTarget,
        start: float,
        setup_time: float = 0.0,
    ) -> Allocation:
        """:meth:`solve` on the C API: the QP's assembly, OSQP's update and solve and the
        command's record in one compiled call (:func:`kernel.solve`); ``osqp_time`` is then
        OSQP's own set-up (``setup_time`` [s], on the first solve), update and solve time. A
        solve that stops at the iteration limit is repeated on a fresh set-up
        (:meth:`OSQPSolver.solve <exo_vsa.allocation.osqp_solver.OSQPSolver.solve>`'s rule)
        through the adapter; its ``osqp_time`` includes both attempts. A Ctrl-C that OSQP
        caught during its solve is raised again here (:meth:`OSQPSolver.solved`)."""
        inputs = self._fill_inputs(jacobian, target)
        out_array = records(command_dtype(self.n), 1)
        result = self._result
        kernel.solve(  # type: ignore[call-arg]
            *inputs,
            engine.calls,
            self.solver.cold,
            *engine.zeros,
            engine.x,
            self._no_x,
            engine.info_words,
            engine.info_reals,
            engine.info_layout,
            out_array,
            result,
        )
        outcome = result[0].tolist()  # SOLVE_RESULT's fields, in order, as Python values
        _, _, _, _, _, update_time, solve_time, accepted, objective, conditioned = outcome
        own_time = setup_time + update_time + solve_time
        solution = self.solver.solved(engine, outcome)
        if solution.status == "maximum iterations reached":  # refreshed, then recorded anew
            solution = self.solver.refresh(*self._vectors)
            self.solution = solution
            own_time += solution.setup_time + solution.update_time + solution.solve_time
            return self._command(jacobian, solution, start, own_time)
        self.solution = solution
        return self._allocation(
            out_array, accepted == 1, objective, conditioned == 1, solution, start, own_time
        )

    def _command(
        self, jacobian: np.ndarray, solution: Solution, start: float, osqp_time: float
    ) -> Allocation:
        """The :class:`Allocation` of ``solution`` (:func:`kernel.record`); counts failures.
        ``start`` is the solve's start (``time.perf_counter``) [s]."""
        out_array = records(command_dtype(self.n), 1)
        accepted, objective, conditioned = kernel.record(
            self.joints,
            self.actuators,
            self._settings,
            jacobian,
            self._no_x if solution.x is None else solution.x,
            solution.found,
            solution.obj_val,
            out_array,
        )
        if accepted:
            kernel.adapt_proximal(self.joints, out_array["compliance"][0])
        return self._allocation(
            out_array, accepted, objective, conditioned, solution, start, osqp_time
        )

    def _allocation(
        self,
        out_array: np.ndarray,
        accepted: bool,
        objective: float,
        conditioned: bool,
        solution: Solution,
        start: float,
        osqp_time: float,
    ) -> Allocation:
        """The :class:`Allocation` of a recorded command ``out_array``; counts failures."""
        fields: dict[str, Any] = {name: out_array[name][0] for name in _COMMAND_ARRAYS}
        fields.update((name, out_array[name][0].view(bool)) for name in _COMMAND_FLAGS)
        compliance_3x3 = out_array["cartesian_compliance"][0]
        stiffness_3x3, singular = out_array["cartesian_stiffness"][0], False
        if not conditioned:
            stiffness_3x3, singular = _inverse_spd(compliance_3x3)
        if not accepted:
            self.failures += 1
            self.solver.discard_warm_start()
        fields.update(
            cartesian_stiffness=stiffness_3x3,
            cartesian_compliance=compliance_3x3,
            status=solution.status,
            iterations=solution.iterations,
            osqp_time=osqp_time,
            objective=objective,
            fallback=not accepted,
            singular=singular,
            active_stiffness=self._no_active,
        )
        fields["solve_time"] = time.perf_counter() - start
        allocation = _new_allocation(fields)
        self.compliance = fields["compliance"]
        self._envelope = out_array["envelope"][0]
        self._last = allocation
        return allocation


def _new_allocation(fields: dict[str, Any]) -> Allocation:
    """An :class:`Allocation` from all its fields, without the frozen dataclass's per-field
    ``object.__setattr__`` (same object, same fields; no ``__post_init__`` exists)."""
    allocation = object.__new__(Allocation)
    allocation.__dict__.update(fields)
    return allocation


def _inverse_spd(matrix: np.ndarray) -> tuple[np.ndarray, bool]:
    """Inverse of a symmetric PSD 3x3 with eigenvalues floored at 1e-12 of the largest."""
    eigenvalues, eigenvectors = np.linalg.eigh(matrix)
    floor = 1e-12 * max(float(eigenvalues.max()), 1e-300)
    singular = bool(eigenvalues.min() < floor)
    inverse = (eigenvectors / np.maximum(eigenvalues, floor)) @ eigenvectors.T
    return inverse, singular
