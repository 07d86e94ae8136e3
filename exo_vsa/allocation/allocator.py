"""The OSQP impedance allocator: task-space impedance goals -> per-joint stiffness and torque.

Built once with a fixed sparsity pattern; each tick updates the matrix values and vectors with
OSQP's ``update()`` and warm-starts from the previous solution. On any failure (status not
``solved``, NaN, time limit) the tick returns the documented safe command and the next tick
cold-starts; :meth:`ImpedanceAllocator.solve` never raises once its inputs passed validation.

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
from dataclasses import dataclass
from typing import Any

import numpy as np
import osqp
import pinocchio as pin
import scipy.sparse as sparse

from exo_vsa.actuator import DSOVSAParams, vsm
from exo_vsa.allocation import kernel
from exo_vsa.allocation.envelope import envelope_constants, true_envelope
from exo_vsa.allocation.problem import (
    ROWS_PER_JOINT,
    TORQUE_PRIORITY,
    AllocationProblem,
    build_problem,
    projector_of,
    sparsity,
    stiffness_relative_terms,
)
from exo_vsa.allocation.target import ImpedanceTarget
from exo_vsa.exceptions import ParameterError

#: OSQP's infinity (bounds beyond it are treated as absent).
OSQP_INFINITY = float(osqp.constant("OSQP_INFTY"))
_sqrt = math.sqrt
_isfinite = math.isfinite
#: OSQP status names accepted as a solution.
ACCEPTED_STATUS = ("solved",)
TORQUE_CUT_TOLERANCE = kernel.TORQUE_CUT_TOLERANCE


class FrameNotFound(ParameterError):  # noqa: N818 - pink's name for the same error
    """A frame name is not in the model (the message lists the frames)."""

    def __init__(self, name: str, frames: list[str]) -> None:
        super().__init__("frame", name, f"one of the model's frames {frames}")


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
            Default 5 ms (200 Hz).
        rate_limit: Apply the pivot rate limit (documented off-switch for tests/offline use).
        pivot_rate: Pivot speed limit [m/s]; ``None`` = stroke / stiffness_variation_time
            (0.06 m / 0.82 s = 0.073 m/s, paper Table I).
        softness_weight: Weight of the preference for compliance [-] (see ``problem``): free
            joints soften by up to ``softness_weight / (2 proximal_weight * 0.1)`` (a factor 1.5
            to 2) per solve, within the rate limit.
        proximal_weight: Weight of the proximal term in relative compliance [-] (``problem``).
        symmetric_weight: Weight of the stiffness-relative match [-] (``problem``): 0 (default)
            is the reference's compliance-relative form; 1 weighs too stiff and too soft alike
            (an unreachable target is then missed in both directions, in log terms).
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
        initial_pivot: Pivot the allocator assumes before its first solve [m].
    """

    pivot_min: float = 0.003
    pivot_max: float = 0.059
    period: float = 0.005
    rate_limit: bool = True
    pivot_rate: float | None = None
    softness_weight: float = 1e-2
    proximal_weight: float = 1e-2
    symmetric_weight: float = 0.0
    envelope_use: float = 0.8
    envelope_margin: float = 1e-3
    eps: float = 1e-5
    max_iter: int = 4000
    time_limit: float | None = None
    initial_pivot: float = 0.030

    def __post_init__(self) -> None:
        for name in ("pivot_min", "pivot_max", "period", "eps", "initial_pivot"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(name, value, "a finite value > 0")
        if self.pivot_min >= self.pivot_max:
            raise ParameterError("pivot_min", self.pivot_min, f"< pivot_max = {self.pivot_max}")
        if self.pivot_rate is not None and not (
            math.isfinite(self.pivot_rate) and self.pivot_rate > 0.0
        ):
            raise ParameterError("pivot_rate", self.pivot_rate, "None or a finite value > 0 [m/s]")
        for name in ("softness_weight", "proximal_weight", "envelope_margin", "symmetric_weight"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ParameterError(name, value, "a finite value >= 0")
        if self.envelope_margin >= 0.5:
            raise ParameterError("envelope_margin", self.envelope_margin, "a value in [0, 0.5)")
        if not 0.0 < self.envelope_use <= 1.0:
            raise ParameterError("envelope_use", self.envelope_use, "a value in (0, 1]")
        if self.time_limit is not None and not (
            math.isfinite(self.time_limit) and self.time_limit > 0.0
        ):
            raise ParameterError("time_limit", self.time_limit, "None or a finite value > 0 s")
        if self.max_iter < 1:
            raise ParameterError("max_iter", self.max_iter, "an integer >= 1")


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
        status: OSQP status name (``"solved"``, ...) or ``"not_run"``.
        iterations: OSQP iterations.
        solve_time: Wall time of the whole ``solve`` call [s].
        osqp_time: Wall time of OSQP's update and solve [s] (setup included on the first call).
        objective: Objective value [-].
        fallback: The safe command was used (solver failure).
        torque_cut: Per joint: the torque differs from its demand (infeasible demand).
        envelope_corrected: Per joint: the solved torque lay outside the true envelope and was
            brought back onto it (should not happen; reported if it does).
        rate_limited: Per joint: the compliance sits on a rate-limit bound.
        singular: The achieved Cartesian compliance is (near) singular.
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

    @property
    def cut(self) -> bool:
        """Whether any demand was cut (torque cut or envelope correction)."""
        return bool(self.torque_cut.any() or self.envelope_corrected.any())


@dataclass
class _Joints:
    """Per-joint constants, computed once."""

    constants: tuple[np.ndarray, ...]
    stroke: np.ndarray
    gain: np.ndarray
    pivot_min: np.ndarray
    pivot_max: np.ndarray
    pivot_step: np.ndarray
    compliance_min: np.ndarray
    compliance_max: np.ndarray


def _joints(params: tuple[DSOVSAParams, ...], settings: AllocatorSettings) -> _Joints:
    for index, p in enumerate(params):
        if not settings.pivot_max < p.stroke:
            raise ParameterError(
                "pivot_max", settings.pivot_max, f"< stroke {p.stroke} m of actuator {index}"
            )
    stroke = np.array([p.stroke for p in params])
    rate = np.array([settings.pivot_rate or p.stroke / p.stiffness_variation_time for p in params])
    stiff = np.array([vsm.stiffness(p, settings.pivot_max) for p in params])
    soft = np.array([vsm.stiffness(p, settings.pivot_min) for p in params])
    return _Joints(
        constants=envelope_constants(params),
        stroke=stroke,
        gain=np.array([p.lever_gain for p in params]),
        pivot_min=np.full(len(params), settings.pivot_min),
        pivot_max=np.full(len(params), settings.pivot_max),
        pivot_step=rate * settings.period if settings.rate_limit else np.full(len(params), np.inf),
        compliance_min=1.0 / stiff,
        compliance_max=1.0 / soft,
    )


def pivot_of_compliance(compliance: np.ndarray, stroke: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """Pivot [m] of a compliance [rad/(N·m)]: ``l_t / (1 + sqrt(r_tau^2 k_s c))``."""
    return stroke / (1.0 + np.sqrt(gain * compliance))


def compliance_of_pivot(pivot: np.ndarray, stroke: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """Compliance [rad/(N·m)] at a pivot in (0, l_t) [m]: inverse of the stiffness law."""
    return ((stroke - pivot) / pivot) ** 2 / gain


class ImpedanceAllocator:
    """Chooses every joint's stiffness and torque for an impedance target, with OSQP.

    The QP of :mod:`exo_vsa.allocation.problem` is set up once with a fixed sparsity pattern;
    each :meth:`solve` writes only the values that change into preallocated buffers (the
    reference assembly :meth:`build` is kept for inspection, and a test checks both agree) and
    calls OSQP's extension object directly (``update_data_mat``/``update_data_vec``/``solve``):
    the public ``OSQP.update``/``OSQP.solve`` wrappers add Python bookkeeping per call
    (``bench/allocator.py`` measures both).

    Args:
        exo: An ``ExoModel`` (``model``, ``actuator_params``, ``v_indices``, ``hand_frame``).
        settings: Allocator parameters.
        osqp_settings: Extra OSQP settings (override the defaults set here).
    """

    def __init__(
        self,
        exo: Any,
        settings: AllocatorSettings | None = None,
        **osqp_settings: Any,
    ) -> None:
        self.settings = settings or AllocatorSettings()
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
        self.joints = _joints(self.params, self.settings)
        pattern_p, pattern_a = sparsity(n)
        # CSC order (column-major) of the structural entries.
        columns_p, rows_p = np.nonzero(pattern_p.T)
        columns_a, rows_a = np.nonzero(pattern_a.T)
        self._p_index: tuple[np.ndarray, np.ndarray] = (rows_p, columns_p)
        self._a_index: tuple[np.ndarray, np.ndarray] = (rows_a, columns_a)
        self._osqp_settings = {
            "verbose": False,
            "eps_abs": self.settings.eps,
            "eps_rel": self.settings.eps,
            "max_iter": self.settings.max_iter,
            "polishing": False,
            "warm_starting": True,
        }
        if self.settings.time_limit is not None:
            self._osqp_settings["time_limit"] = self.settings.time_limit
        self._osqp_settings.update(osqp_settings)
        self._solver: osqp.OSQP | None = None
        self._target: ImpedanceTarget | None = None
        self._buffers(n)
        self.reset()

    def _buffers(self, n: int) -> None:
        """Preallocate the per-tick arrays and the index maps into OSQP's CSC data."""
        rows_p, cols_p = self._p_index
        block = cols_p < n
        self._p_cc = (rows_p[block], cols_p[block])  # compliance block, CSC order
        self._p_cc_diag = np.nonzero(block & (rows_p == cols_p))[0]
        self._px = np.zeros(len(rows_p))
        self._ax = np.zeros(len(self._a_index[0]))
        rows_a, cols_a = self._a_index
        negative = (cols_a >= n) & (rows_a >= 2 * n) & ((rows_a - 2 * n) % 2 == 1)
        self._ax[:] = np.where(negative, -1.0, 1.0)
        self._ax_slope = np.array(
            [np.nonzero((cols_a == i) & (rows_a >= 2 * n))[0] for i in range(n)]
        )  # (n, 4) positions of the tangent slopes
        m = ROWS_PER_JOINT * n
        self._q = np.zeros(2 * n)
        # OSQP's extension wants its own infinity (the public wrapper clamps; we bypass it).
        self._l = np.full(m, -OSQP_INFINITY)
        box = self.settings.envelope_use * (1.0 - self.settings.envelope_margin)
        self._l[n : 2 * n] = -box  # see build_problem
        self._u = np.zeros(m)
        self._u[n : 2 * n] = box
        self._zeros_x, self._zeros_y = np.zeros(2 * n), np.zeros(m)
        self._w_tau = math.nan  # no torque weight loaded yet
        j = self.joints
        theta, spring, nominal = j.constants
        # Per-joint constants (K_* columns of exo_vsa.allocation.kernel, in that order).
        self._floats = [
            tuple(
                float(v)
                for v in (
                    j.stroke[i],
                    j.gain[i],
                    j.pivot_step[i],
                    j.compliance_min[i],
                    j.compliance_max[i],
                    theta[i],
                    spring[i],
                    nominal[i],
                )
            )
            for i in range(n)
        ]
        # the compiled per-solve arithmetic's inputs (exo_vsa.allocation.kernel)
        self._joint_constants = np.array(self._floats)
        self._slope_at = self._ax_slope.astype(np.int64)
        self._pairs = np.array(self._p_cc, dtype=np.int64).T.copy()
        self._diagonal = self._p_cc_diag.astype(np.int64)
        self._shrink = self.settings.envelope_use * (1.0 - self.settings.envelope_margin)
        self._bounds = np.zeros((n, 2))
        self._gram = np.zeros((n, n))
        self._envelope = np.zeros(n)  # true envelope at the last solve's compliance [N·m]
        self._last: Allocation | None = None
        self._scratch = np.zeros((5, n))  # w_soft, w_prox, share, curvature, linear
        self._no_sym = (np.zeros((n, n)), np.zeros(n))
        self._no_joint = (np.zeros(n), np.zeros(n))

    # -- state --------------------------------------------------------------------------------
    def reset(self, stiffness: np.ndarray | None = None) -> None:
        """Forget the previous solution; assume ``stiffness`` [N·m/rad] (default: initial pivot)."""
        if stiffness is None:
            pivot = np.full(self.n, self.settings.initial_pivot)
            compliance = compliance_of_pivot(pivot, self.joints.stroke, self.joints.gain)
        else:
            stiffness = np.array(stiffness, dtype=float)
            if stiffness.shape != (self.n,) or not (np.isfinite(stiffness) & (stiffness > 0)).all():
                raise ParameterError("stiffness", stiffness, f"({self.n},) finite values > 0")
            compliance = 1.0 / stiffness
        self.compliance = compliance
        self._cold = True
        self.failures = 0

    def torque_limit(self, allocation: Allocation) -> np.ndarray:
        """Torque magnitude [N·m] each joint may be commanded at ``allocation``'s stiffness:
        ``envelope_use`` times the true envelope (the bound the QP itself respects)."""
        if allocation is self._last:  # the envelope the solve just checked against
            return self.settings.envelope_use * self._envelope
        envelope = true_envelope(allocation.compliance, *self.joints.constants)
        return np.asarray(self.settings.envelope_use * envelope)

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
        """(n, 2) compliance box for the next solve [rad/(N·m)]: range and rate limit.

        The pivot may move ``pivot_rate * period`` per solve; if the current pivot lies outside
        ``[pivot_min, pivot_max]`` and one step cannot reach it (e.g. the first tick), the box is
        the single point one step toward the range.
        """
        j = self.joints
        bounds = np.empty((self.n, 2))
        for i in range(self.n):
            bounds[i] = self._joint_bounds(i, float(self.compliance[i]))
        del j
        return bounds

    def _joint_bounds(self, i: int, compliance: float) -> tuple[float, float]:
        stroke, gain, step = self._floats[i][:3]
        low_pivot, high_pivot = self.settings.pivot_min, self.settings.pivot_max
        pivot = stroke / (1.0 + math.sqrt(gain * compliance))
        low = max(pivot - step, low_pivot)
        high = min(pivot + step, high_pivot)
        if low > high:
            low = high = pivot + step if pivot < low_pivot else pivot - step
        # Stiffer (larger pivot) = less compliant.
        return ((stroke - high) / high) ** 2 / gain, ((stroke - low) / low) ** 2 / gain

    def build(self, q: np.ndarray, target: ImpedanceTarget) -> AllocationProblem:
        """This tick's QP (the reference assembly of what OSQP is given), for inspection."""
        self._check(q, target)
        jacobian = self.jacobian(q, target.frame)
        return build_problem(
            jacobian,
            target.sqrt_stiffness,
            target.rank,
            self._demand(jacobian, target),
            target.joint_stiffness,
            self._weights(target),
            self.compliance_bounds(),
            self.compliance,
            self.joints.constants,
            self.settings.envelope_use,
            self.settings.envelope_margin,
            self.settings.symmetric_weight,
        )

    def _weights(self, target: ImpedanceTarget) -> tuple:
        return (
            target.cartesian_weight,
            np.broadcast_to(np.asarray(target.joint_stiffness_weight, float), (self.n,)),
            target.torque_weight,
            self.settings.softness_weight,
            self.settings.proximal_weight,
        )

    @staticmethod
    def _demand(jacobian: np.ndarray, target: ImpedanceTarget) -> np.ndarray:
        n = jacobian.shape[1]
        demand = np.zeros(n) if target.joint_torque is None else target.joint_torque.copy()
        if target.wrench is not None:
            demand += jacobian.T @ target.wrench
        return demand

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
        """Per-target constants (recomputed only when the target object changes)."""
        w_cart = target.cartesian_weight
        self._w_cart = w_cart
        self._joint_target = None
        constant = w_cart * target.rank
        if target.joint_stiffness is not None:
            w_joint = self._weights(target)[1]
            self._joint_target = (np.array(w_joint, dtype=float), target.joint_stiffness)
            constant += float(np.sum(w_joint))
        w_tau = target.torque_weight * TORQUE_PRIORITY
        if w_tau != self._w_tau:  # the torque weight rarely changes between targets
            self._px[len(self._p_cc[0]) :] = 2.0 * w_tau
            self._q_torque = -2.0 * w_tau / self.joints.constants[2]
            self._w_tau = w_tau
        self._constant = constant
        self._target = target
        if self.settings.symmetric_weight > 0.0:
            self._projector = projector_of(target.sqrt_stiffness)

    def _fill(self, jacobian: np.ndarray, target: ImpedanceTarget) -> tuple:
        """Write this tick's values into the buffers (same values as :meth:`build`): the
        matrix products in numpy, the per-joint arithmetic in :func:`kernel.fill`.

        Returns:
            ``(demand [N·m], compliance bounds (n, 2) [rad/(N·m)])``.
        """
        if target is not self._target:
            self._load_target(target)
        scale = self.compliance
        self._previous = scale
        self._symmetric_constant = 0.0
        w_sym = self.settings.symmetric_weight
        h2, b2 = self._no_sym
        if w_sym > 0.0:
            weighted = target.sqrt_stiffness @ jacobian[:3]
            h2, b2, c2 = stiffness_relative_terms(weighted, scale, self._projector)
            self._symmetric_constant = w_sym * c2
        joint_weight, joint_stiffness = (
            self._no_joint if self._joint_target is None else self._joint_target
        )
        demand = self._demand(jacobian, target)
        w_soft, w_prox, share, curvature, linear = self._scratch
        kernel.fill(
            target.sqrt_stiffness,
            jacobian,
            self._gram,
            scale,
            self._w_cart,
            self._pairs,
            self._diagonal,
            joint_weight,
            joint_stiffness,
            self._joint_target is not None,
            h2,
            b2,
            w_sym,
            self.settings.softness_weight,
            self.settings.proximal_weight,
            demand,
            self._q_torque,
            self._joint_constants,
            self._shrink,
            self.settings.pivot_min,
            self.settings.pivot_max,
            self._slope_at,
            self._px,
            self._q,
            self._ax,
            self._l,
            self._u,
            self._bounds,
            w_soft,
            w_prox,
            share,
            curvature,
            linear,
        )
        self._regularisation = (w_soft, w_prox)  # this solve's (scratch rows)
        return demand, self._bounds

    # -- solve --------------------------------------------------------------------------------
    def solve(self, q: np.ndarray, target: ImpedanceTarget) -> Allocation:
        """Allocate stiffness and torque for ``target`` at configuration ``q`` [rad].

        Raises:
            ParameterError: Before OSQP is called, for a wrongly shaped or non-finite ``q``, a
                per-joint array of the wrong size or an unknown frame. Solver failures never
                raise: they return the safe command (``fallback``).
        """
        start = time.perf_counter()
        self._check(q, target)
        jacobian = self.jacobian(q, target.frame)
        demand, bounds = self._fill(jacobian, target)
        status, iterations, obj_val, x = "not_run", 0, math.nan, None
        osqp_start = time.perf_counter()
        try:
            x, status, iterations, obj_val = self._osqp()
        except Exception as error:  # noqa: BLE001 - a loop never dies on a solver failure
            status = f"error: {type(error).__name__}"
        osqp_time = time.perf_counter() - osqp_start
        n = self.n
        compliance = np.empty(n)
        floats = np.empty((3, n))  # stiffness, torque, pivot
        flags = np.empty((3, n), dtype=bool)  # torque cut, envelope corrected, rate limited
        cartesian_compliance = np.empty((3, 3))
        cartesian_stiffness = np.empty((3, 3))
        w_soft, w_prox = self._regularisation
        accepted, objective, conditioned = kernel.record(
            jacobian,
            x if x is not None else self._zeros_x,
            status in ACCEPTED_STATUS and x is not None,
            self._previous,
            bounds,
            demand,
            self._joint_constants,
            compliance,
            floats,
            flags,
            cartesian_compliance,
            obj_val + self._constant + self._symmetric_constant,
            self._w_tau,
            w_soft,
            w_prox,
            self._envelope,
            cartesian_stiffness,
        )
        singular = False
        if not conditioned:
            cartesian_stiffness, singular = _inverse_spd(cartesian_compliance)
        if accepted:
            self._cold = False
        else:
            self._cold = True
            self.failures += 1
        self.compliance = compliance
        allocation = _new_allocation(
            {
                "stiffness": floats[0],
                "compliance": compliance,
                "torque": floats[1],
                "pivot": floats[2],
                "torque_demand": demand,
                "cartesian_stiffness": cartesian_stiffness,
                "cartesian_compliance": cartesian_compliance,
                "status": status,
                "iterations": iterations,
                "solve_time": time.perf_counter() - start,
                "osqp_time": osqp_time,
                "objective": objective,
                "fallback": not accepted,
                "torque_cut": flags[0],
                "envelope_corrected": flags[1],
                "rate_limited": flags[2],
                "singular": singular,
            }
        )
        self._last = allocation
        return allocation

    def _osqp(self) -> tuple[np.ndarray, str, int, float]:
        if self._solver is None:
            n2, m = 2 * self.n, len(self._l)
            solver = osqp.OSQP()
            solver.setup(
                _csc(self._px, self._p_index, (n2, n2)),
                self._q,
                _csc(self._ax, self._a_index, (m, n2)),
                self._l,
                self._u,
                **self._osqp_settings,
            )
            self._solver = solver
        engine = self._solver._solver
        engine.update_data_mat(P_x=self._px, P_i=None, A_x=self._ax, A_i=None)
        engine.update_data_vec(q=self._q, l=self._l, u=self._u)
        if self._cold:
            engine.warm_start(self._zeros_x, self._zeros_y)
        engine.solve()
        info = engine.info
        status = str(info.status)
        return engine.solution.x, status, int(info.iter), float(info.obj_val)


def _new_allocation(fields: dict[str, Any]) -> Allocation:
    """An :class:`Allocation` from all its fields, without the frozen dataclass's per-field
    ``object.__setattr__`` (same object, same fields; no ``__post_init__`` exists)."""
    allocation = object.__new__(Allocation)
    allocation.__dict__.update(fields)
    return allocation


def _csc(values: np.ndarray, index: tuple[np.ndarray, np.ndarray], shape: tuple[int, int]) -> Any:
    rows, cols = index
    indptr = np.searchsorted(cols, np.arange(shape[1] + 1))
    return sparse.csc_matrix((values, rows, indptr), shape=shape)


def _inverse_spd(matrix: np.ndarray) -> tuple[np.ndarray, bool]:
    """Inverse of a symmetric PSD 3x3 with eigenvalues floored at 1e-12 of the largest."""
    inverse = np.empty((3, 3))
    if kernel.inverse_3x3(np.ascontiguousarray(matrix, dtype=float), inverse):
        return inverse, False  # well conditioned: the adjugate, exact algebra
    eigenvalues, eigenvectors = np.linalg.eigh(matrix)
    floor = 1e-12 * max(float(eigenvalues.max()), 1e-300)
    singular = bool(eigenvalues.min() < floor)
    inverse = (eigenvectors / np.maximum(eigenvalues, floor)) @ eigenvectors.T
    return inverse, singular


def loaded_cartesian_stiffness(
    exo: Any,
    q: np.ndarray,
    stiffness: np.ndarray,
    wrench: np.ndarray,
    frame: str | None = None,
    step: float = 1e-6,
) -> np.ndarray:
    r"""Cartesian stiffness [N/m] including the load term of the congruence transform.

    Joint-space stiffness under a wrench F held at the frame: :math:`K_q = \mathrm{diag}(k) -
    \partial (J^T F)/\partial q` (the geometric term, by central differences of Pinocchio's
    frame Jacobian); its Cartesian image is :math:`(J K_q^{-1} J^T)^{-1}` (linear part).

    Args:
        exo: The ExoModel.
        q: Configuration [rad].
        stiffness: Joint stiffness (n,) [N·m/rad].
        wrench: (6,) wrench at the frame [N, N·m], world-aligned.
        frame: Frame name (default: hand).
        step: Finite-difference step [rad].
    """
    model, data = exo.model, exo.model.createData()
    frame_id = model.getFrameId(frame or exo.hand_frame)
    v_idx = list(exo.v_indices)
    n = len(v_idx)

    def torque(config: np.ndarray) -> np.ndarray:
        jac = pin.computeFrameJacobian(model, data, config, frame_id, pin.LOCAL_WORLD_ALIGNED)
        return np.asarray(jac[:, v_idx].T @ wrench)

    geometric = np.zeros((n, n))
    for k, index in enumerate(v_idx):
        dv = np.zeros(model.nv)
        dv[index] = step
        plus = torque(pin.integrate(model, q, dv))
        minus = torque(pin.integrate(model, q, -dv))
        geometric[:, k] = (plus - minus) / (2.0 * step)
    joint = np.diag(stiffness) - geometric
    jac = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)[:3, v_idx]
    compliance = jac @ np.linalg.solve(joint, jac.T)
    return np.linalg.inv(compliance)
