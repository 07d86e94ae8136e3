"""What the motors render on top of the physical springs: damping and the active stiffness.

:class:`RenderedImpedance` is the simulator's small stateful part of the impedance (it holds
only its velocity filter and the matrices of the last solve):

- after every allocator solve, :meth:`RenderedImpedance.update` resolves the target's damping
  (:func:`exo_vsa.allocation.damping.joint_damping`) against the rendered stiffness (the
  springs' plus the active part ``J^T K_a J``) and the joint-space inertia at the posture
  (Pinocchio ``crba``, the arm included); with compliant cuffs (``coupling``) each joint's
  damping is then capped by :func:`~exo_vsa.allocation.damping.cap_damping` against the
  exoskeleton links' own inertia (the motors act on those links, strapped to the arm only
  through the cuffs' springs);
- on every control tick, :meth:`RenderedImpedance.torque` reads the modelled output encoders
  (quantised to ``SimSettings.output_encoder_resolution``), differentiates and low-pass filters
  them (first order, ``SimSettings.velocity_cutoff``) and returns the feed-forward torque
  ``-D (qdot_est - qdot_eq) + J^T K_a^+ (x_eq - x)`` [N·m], with ``qdot_eq`` the rate of the
  task's moving equilibrium (:meth:`Task.equilibrium_rate
  <exo_vsa.tasks.task.Task.equilibrium_rate>`: the reference of a tracking task, through the
  same filter; zero for a held one), so the damping resists leaving the equilibrium's motion,
  not the motion itself (a passive range-of-motion stroke or a reach is not dragged by it,
  and a yielding spasm is met relative to the moving reference), ``x`` the hand at the
  measured posture
  and ``x_eq`` the hand at the task's equilibrium ``q_eq`` (the stiffening part of a hybrid
  field, :mod:`exo_vsa.allocation.hybrid`), and the softening part as a shift of the springs'
  equilibrium, ``equilibrium_shift = -K_q^-1 J^T K_a^- (x_eq - x)`` [rad]: the cascade PI
  renders ``theta_pos,d = q_eq + tau_ff / k``, so the two are the same spring set point, but
  the shift lowers the springs' torque and is not bounded by the feed-forward's envelope (the
  deflection envelope bounds the sum, ``envelope_cut``).

The simulator adds it to the task's feed-forward, which the kernel bounds by the allocated
envelope (``torque_cut`` logged). The true state is not used: the estimate lags the true rate
by about ``1 / (2 pi cutoff)`` plus half a control period.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from exo_vsa._numba import njit, records
from exo_vsa.allocation.damping import (
    _cap_damping,
    _modal_damping,
    _through_cuffs,
    joint_damping,
)
from exo_vsa.allocation.hybrid import softening_part, softening_scale, stiffening_part
from exo_vsa.exceptions import ParameterError
from exo_vsa.sim.cuffs import joint_stiffness
from exo_vsa.sim.kernel import damping_torque, rendering_dtype

if TYPE_CHECKING:
    from exo_vsa.allocation import Allocation, ImpedanceTarget
    from exo_vsa.robot import ExoModel
    from exo_vsa.robot.coupling import CoupledModel
    from exo_vsa.sim.cuffs import CuffParams


def link_inertia(coupling: CoupledModel, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """The exoskeleton links' own joint-space inertia [kg·m^2] (n, n) at the encoders' posture
    ``q`` [rad]: the exoskeleton block of the two-chain model's ``crba`` (the arm at the same
    angles), without the arm the welded model adds."""
    return _CuffTerms(coupling, data).link_inertia(coupling.full_q(q))


def cuff_stiffness(
    coupling: CoupledModel, data: pin.Data, q: np.ndarray, stiffness: np.ndarray
) -> np.ndarray:
    """The cuffs' joint-space stiffness on the exoskeleton's joints [N·m/rad] (n, n) at the
    encoders' posture ``q`` [rad]: ``sum_c J_c^T diag(K_t, K_t, K_t, K_r, K_r, K_r) J_c`` over
    the exoskeleton-side cuff frames (``LOCAL_WORLD_ALIGNED``), with ``stiffness`` = (K_t
    [N/m], tilt, torsion [N·m/rad]) (:class:`~exo_vsa.sim.cuffs.CuffParams`; the rotation
    taken isotropic at the tilt stiffness, the softer of the two)."""
    return _CuffTerms(coupling, data).stiffness(coupling.full_q(q), stiffness)


class _CuffTerms:
    """The coupled model's per-solve quantities :meth:`RenderedImpedance.update` needs, with
    their buffers and index arrays built once: the two-chain posture, the exoskeleton-side
    cuff Jacobians and the mass matrix, from which the cuffs' joint stiffness and the
    exoskeleton links' own inertia follow (:func:`cuff_stiffness`, :func:`link_inertia`)."""

    def __init__(self, coupling: CoupledModel, data: pin.Data) -> None:
        self.coupling, self.data = coupling, data
        self.columns = np.array(coupling.exo_v, dtype=np.int64)
        self.jacobians = np.zeros((len(coupling.exo_frames), 6, coupling.model.nv))
        self.full_q = pin.neutral(coupling.model)

    def posture(self, q: np.ndarray) -> np.ndarray:
        """:meth:`CoupledModel.full_q <exo_vsa.robot.coupling.CoupledModel.full_q>` of the
        encoders' posture ``q`` [rad] (the arm at the same angles), in this object's buffer."""
        return self.coupling.full_q(q, out=self.full_q)

    def cuff_jacobians(self, full_q: np.ndarray) -> np.ndarray:
        """The exoskeleton-side cuff frames' ``LOCAL_WORLD_ALIGNED`` Jacobians (n_cuffs, 6,
        nv) of the two-chain model at ``full_q`` [rad] (this object's buffer)."""
        model, data = self.coupling.model, self.data
        pin.computeJointJacobians(model, data, full_q)
        for c, frame in enumerate(self.coupling.exo_frames):
            self.jacobians[c] = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        return self.jacobians

    def stiffness(self, full_q: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
        """:func:`cuff_stiffness` at the two-chain configuration ``full_q`` [rad]."""
        out = np.empty((len(self.columns), len(self.columns)))
        joint_stiffness(self.cuff_jacobians(full_q), self.columns, stiffness[0], stiffness[1], out)
        return out

    def link_inertia(self, full_q: np.ndarray) -> np.ndarray:
        """:func:`link_inertia` at the two-chain configuration ``full_q`` [rad]."""
        full = pin.crba(self.coupling.model, self.data, full_q)
        return _symmetric_block(full, self.columns)  # type: ignore[no-any-return]


@njit(cache=True)
def _symmetric_block(full, index):  # noqa: ANN001, ANN202
    """``0.5 (A + A^T)`` restricted to rows and columns ``index`` (n,)."""
    n = index.shape[0]
    out = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            out[i, j] = 0.5 * (full[index[i], index[j]] + full[index[j], index[i]])
    return out


@njit(cache=True)
def resolve_damping(  # noqa: PLR0913
    springs,  # noqa: ANN001
    jacobian,  # noqa: ANN001
    active,  # noqa: ANN001
    mass_full,  # noqa: ANN001
    v_index,  # noqa: ANN001
    ratio: float,
    base,  # noqa: ANN001
    cuff_jacobians,  # noqa: ANN001
    columns,  # noqa: ANN001
    cuff,  # noqa: ANN001
    link_mass_full,  # noqa: ANN001
    cuffed: bool,
    out,  # noqa: ANN001
) -> None:
    """One solve's joint damping [N·m·s/rad] into ``out`` (n, n), in one compiled call
    (:meth:`RenderedImpedance.update`): the rendered stiffness ``K_q = diag(springs) + J^T
    K_a J``, the modal damping at ``ratio`` against the welded inertia
    (:func:`~exo_vsa.allocation.damping.modal_damping`; ``ratio`` 0: ``base``, a matrix
    target's D or zeros), then with the cuffs (``cuffed``) raised through their joint
    stiffness (:func:`~exo_vsa.allocation.damping.through_cuffs`, when D is not zero and
    ``cuff`` holds (K_t [N/m], K_r [N·m/rad])) and capped by the exoskeleton links' own
    inertia (:func:`~exo_vsa.allocation.damping.cap_damping`).

    Args:
        springs: The allocated spring stiffness [N·m/rad] (n,).
        jacobian: Translational hand Jacobian (3, n) [m/rad] of the welded model.
        active: Active hand stiffness as rendered [N/m] (3, 3).
        mass_full: The welded model's ``crba`` (nv, nv) [kg·m^2]; ``v_index`` (n,) its
            actuated block.
        base: D when ``ratio`` is 0 (n, n).
        cuff_jacobians: Exoskeleton-side cuff Jacobians of the two-chain model
            (n_cuffs, 6, nv2); ``columns`` (n,) the exoskeleton's velocity indices there.
        cuff: (K_t, K_r) of the cuffs; an empty array: no transmission rule.
        link_mass_full: The two-chain model's ``crba`` (nv2, nv2) [kg·m^2].
    """
    n = springs.shape[0]
    stiffness = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            total = 0.0
            for a in range(3):
                row = 0.0
                for b in range(3):
                    row += active[a, b] * jacobian[b, j]
                total += jacobian[a, i] * row
            stiffness[i, j] = total
        stiffness[i, i] += springs[i]
    mass = _symmetric_block(mass_full, v_index)
    damping = _modal_damping(stiffness, mass, ratio) if ratio > 0.0 else base.copy()
    if cuffed:
        if cuff.shape[0] >= 2 and np.any(damping != 0.0):
            cuffs = np.empty((n, n))
            joint_stiffness(cuff_jacobians, columns, cuff[0], cuff[1], cuffs)
            damping = _through_cuffs(damping, stiffness, cuffs, mass)
        damping = _cap_damping(damping, _symmetric_block(link_mass_full, columns))
    for i in range(n):
        for j in range(n):
            out[i, j] = damping[i, j]


class RenderedImpedance:
    """Damping and active stiffness through the motors (module docstring).

    Args:
        exo: The exoskeleton (model, actuated indices, hand frame).
        resolution: Output encoder resolution [rad/pulse] (0: ideal).
        period: Control period [s].
        cutoff: Velocity filter cut-off [Hz].
        coupling: The two-chain model when the arm is strapped in by compliant cuffs (the
            simulator's ``coupling``), None when it is welded (no cap on the damping).

    Attributes:
        damping: Joint damping matrix of the last solve [N·m·s/rad] (n, n).
        active_stiffness: Active hand stiffness of the last solve as rendered [N/m] (3, 3),
            ``s K_a^+ - c K_a^-``: its stiffening part scaled by ``active_scale`` s [-] so that
            no joint renders more active stiffness ``(J^T K_a^+ J)_ii`` than its spring's
            (passivity), its softening part by ``softening_scale`` c [-] so that the hand's
            total stays positive semi-definite (:mod:`exo_vsa.allocation.hybrid`).
        velocity: Filtered encoder velocity [rad/s] (n,).
        reference_rate: Filtered equilibrium rate the damping is relative to [rad/s] (n,).
        equilibrium_shift: This control tick's shift of the springs' equilibrium [rad] (n,):
            the softening part of the active stiffness, ``-K_q^-1 J^T c K_a^- (x_eq - x)``
            with K_q the allocated joint stiffness (:mod:`exo_vsa.allocation.hybrid`).
    """

    def __init__(
        self,
        exo: ExoModel,
        resolution: float,
        period: float,
        cutoff: float,
        coupling: CoupledModel | None = None,
        cuff: CuffParams | None = None,
    ) -> None:
        self.model, self.data = exo.model, exo.model.createData()
        self._coupled = (
            None if coupling is None else _CuffTerms(coupling, coupling.model.createData())
        )
        self._cuff_stiffness = np.zeros(0) if cuff is None else cuff.pack()[:2].copy()
        self.q_index = np.array(exo.q_indices, dtype=np.int64)
        self.v_index = np.array(exo.v_indices, dtype=np.int64)
        self._block = np.ix_(self.v_index, self.v_index)
        self.frame = exo.hand_frame_id
        self.resolution, self.period = resolution, period
        self.blend = 1.0 - math.exp(-2.0 * math.pi * cutoff * period)
        n = len(self.q_index)
        # the per-tick state the compiled damping_torque reads and writes (sim.kernel)
        self._state = state = records(rendering_dtype(n, self.model.nq), 1)
        state["q_index"] = self.q_index
        state["blend"], state["period"], state["resolution"] = self.blend, period, resolution
        self.velocity = state["velocity"][0]
        self.reference_rate = state["reference_rate"][0]
        self._measured = state["measured"][0]
        self.active_stiffness = np.zeros((3, 3))
        self.active_scale = 1.0
        self.equilibrium_shift = np.zeros(n)
        self.spring_stiffness = np.ones(n)
        self._stiffening = self._softening = self.active_stiffness
        self._torque = np.zeros(n)
        self._no_rate = np.zeros(n)
        self._shifting = False
        self._zero = np.zeros((n, n))
        self._no_jacobians = np.zeros((0, 6, self.model.nv))

    def update(self, q: np.ndarray, target: ImpedanceTarget, allocation: Allocation) -> None:
        """Resolve the damping and take the active stiffness of a new solve at ``q`` [rad]
        (Pinocchio's Jacobians and mass matrices here, the rest in one compiled call,
        :func:`resolve_damping`)."""
        jacobian = self._jacobian(q)
        self.active_stiffness = self._passive(allocation, jacobian)
        mass = pin.crba(self.model, self.data, q)
        if target.damped_by_matrix or target.damping_ratio == 0.0:
            ratio, base = 0.0, joint_damping(target, self._zero, self._zero, jacobian)
        else:
            ratio, base = float(target.damping_ratio), self._zero
        coupled = self._coupled
        if coupled is None:
            cuff_jacobians, link_mass, columns = self._no_jacobians, mass, self.v_index
        else:  # the motors damp the exoskeleton's links, not the arm
            full_q = coupled.posture(q)
            cuff_jacobians = coupled.cuff_jacobians(full_q)
            link_mass = pin.crba(coupled.coupling.model, coupled.data, full_q)
            columns = coupled.columns
        resolve_damping(
            np.ascontiguousarray(allocation.stiffness, dtype=float),
            jacobian,
            np.ascontiguousarray(self.active_stiffness, dtype=float),
            mass,
            self.v_index,
            ratio,
            base,
            cuff_jacobians,
            columns,
            self._cuff_stiffness,
            link_mass,
            coupled is not None,
            self.damping,
        )

    @property
    def active_stiffness(self) -> np.ndarray:
        """Active hand stiffness of the last solve as rendered [N/m] (3, 3) (class docstring)."""
        return self._active_stiffness

    @active_stiffness.setter
    def active_stiffness(self, value: np.ndarray) -> None:
        self._active_stiffness = value
        self._active = bool(np.any(value))  # read on every control tick (:meth:`torque`)

    @property
    def shifting(self) -> bool:
        """Whether the last control tick (:meth:`torque`) rendered an active stiffness, so
        that :attr:`equilibrium_shift` may be non-zero (False: it is zero)."""
        return self._shifting

    @property
    def damping(self) -> np.ndarray:
        """Joint damping matrix of the last solve [N·m·s/rad] (n, n)."""
        return self._state["damping"][0]  # type: ignore[no-any-return]

    @damping.setter
    def damping(self, value: np.ndarray) -> None:
        self._state["damping"][0] = value

    def _passive(self, allocation: Allocation, jacobian: np.ndarray) -> np.ndarray:
        """The allocation's active stiffness [N/m] (3, 3) as rendered: its stiffening part
        scaled by ``active_scale`` so that no joint renders more of it than its spring has,
        then its softening part by ``softening_scale`` so that the hand's total stays positive
        semi-definite (:mod:`exo_vsa.allocation.hybrid`, rules 2 and 3). Both scales are
        attributes; the rendered matrix is what the simulator logs."""
        active = allocation.active_stiffness
        self.active_scale = self.softening_scale = 1.0
        self.spring_stiffness = allocation.stiffness
        self._stiffening = self._softening = active
        if not active.any():
            return active
        stiffening, softening = stiffening_part(active), softening_part(active)
        joint_active = np.einsum("ki,kl,li->i", jacobian, stiffening, jacobian)
        ratio = float(np.max(joint_active / allocation.stiffness))
        self.active_scale = min(1.0, 1.0 / ratio) if ratio > 0.0 else 1.0
        stiffening = self.active_scale * stiffening
        if softening.any():
            springs = allocation.cartesian_stiffness + stiffening
            self.softening_scale = softening_scale(springs, softening)
        self._stiffening, self._softening = stiffening, self.softening_scale * softening
        return self._stiffening - self._softening  # type: ignore[no-any-return]

    def _jacobian(self, q: np.ndarray) -> np.ndarray:
        full = pin.computeFrameJacobian(
            self.model, self.data, q, self.frame, pin.LOCAL_WORLD_ALIGNED
        )
        return full[:3][:, self.v_index]  # type: ignore[no-any-return]

    def _hand(self, q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.frame).translation.copy()  # type: ignore[no-any-return]

    def torque(
        self, q: np.ndarray, q_eq: np.ndarray, equilibrium_rate: np.ndarray | None = None
    ) -> np.ndarray:
        """This control tick's rendered feed-forward [N·m] (n,) from the encoders at ``q``
        [rad], the damping acting on the rate relative to ``equilibrium_rate`` [rad/s] (n,)
        (the task's moving equilibrium; None: held), which passes through the same filter as
        the encoders' rate so that the two carry the same lag. The returned array is this
        object's buffer: the next call overwrites it (copy it to keep it)."""
        held = equilibrium_rate is None  # a held equilibrium: its filtered rate decays
        rate = self._no_rate if held else np.asarray(equilibrium_rate, dtype=float)
        if rate.shape != self._no_rate.shape:  # the compiled call does not bounds-check
            raise ParameterError(
                "equilibrium_rate", rate.shape, f"shape {self._no_rate.shape} [rad/s]"
            )
        torque = self._torque
        damping_torque(self._state, q, rate, held, torque)
        measured = self._measured
        self.equilibrium_shift[:] = 0.0
        self._shifting = self._active
        if self._active:
            equilibrium = measured.copy()
            equilibrium[self.q_index] = q_eq
            offset = self._hand(equilibrium) - self._hand(measured)
            jacobian_t = self._jacobian(measured).T
            torque += jacobian_t @ (self._stiffening @ offset)
            # softening: the springs' equilibrium follows the hand (theta_pos,d = q_eq +
            # tau / k), outside the feed-forward's envelope bound: it lowers the springs' torque
            self.equilibrium_shift[:] = -(jacobian_t @ (self._softening @ offset))
            self.equilibrium_shift /= self.spring_stiffness
        return torque  # type: ignore[no-any-return]


__all__ = ["RenderedImpedance", "cuff_stiffness", "link_inertia", "resolve_damping"]
