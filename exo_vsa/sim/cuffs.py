"""The cuffs: 6-D spring-dampers between the exoskeleton and the patient's skin.

A cuff is a padded shell strapped around a segment. Its exoskeleton frame (``upper_arm_cuff``,
``forearm_cuff``) and the skin patch it is strapped to (``arm_upper_arm_cuff``,
``arm_forearm_cuff``, :mod:`exo_vsa.robot.coupling`) coincide at the donning posture; any
difference in pose between them strains the straps, the padding and the soft tissue under them
(reference notes section 5):

.. math::
    F = K_t e_p + C_t \\dot e_p, \\qquad
    M = R_a (K_r \\varphi + C_r R_a^T \\Delta\\omega), \\qquad
    \\varphi = \\log(R_a^T R_e)

with :math:`e_p = p_e - p_a` the cuff's offset from the patch (world frame), :math:`\\varphi`
the rotation vector from patch to cuff in the patch frame (z along the segment), and
:math:`\\Delta\\omega` the relative angular velocity; :math:`(F, M)` acts on the arm at the patch
and :math:`(-F, -M)` on the exoskeleton at the cuff. Joint torques follow from Pinocchio's frame
Jacobians (``LOCAL_WORLD_ALIGNED``): :math:`\\tau = J_a^T (F, M) - J_e^T (F, M)`; the part on the
arm's joints, :math:`\\sum_c J_{a,c}^T (F_c, M_c)`, is the interaction torque (the torque the
exoskeleton applies to the arm's joints). The translational law is the gradient of
:math:`\\tfrac12 K_t |e_p|^2` exactly; the rotational one to first order in
:math:`\\varphi` (a few degrees at most), which the energy test measures.

Parameters (:class:`CuffParams`), documented reasoning rather than one measurement:

- Translational stiffness 3 kN/m, the same in every direction: the middle of the 1-5 kN/m range
  the issue states for strapped cuffs. A check from tissue properties: the compliance is the
  soft tissue (skin, fat, relaxed muscle) sheared and compressed between the shell and the bone;
  with a contact area of about 0.01-0.015 m² (a 8 cm wide shell over half the circumference of a
  9 cm arm), a tissue layer of 2-3 cm and an effective shear modulus of 5-10 kPa (relaxed
  muscle and fat in indentation are tens of kPa in Young's modulus), ``G A / t`` gives
  1.7-7.5 kN/m: the same order. Normal and shear stiffness are taken equal (documented
  simplification: it keeps the law a potential's gradient in every frame).
- Rotational stiffness, from the same tissue spread over the shell: tilting the shell about an
  axis normal to the segment moves its ends by ``+-L/2 * angle``: ``K_t L^2 / 12`` with
  ``L = 0.08 m`` gives 1.6 N·m/rad (:attr:`CuffParams.tilt_stiffness` 2 N·m/rad); twisting it
  about the segment shears the tissue at the radius ``r`` (0.035-0.045 m): ``K_t r^2`` =
  3.7-6.1 N·m/rad (:attr:`CuffParams.torsion_stiffness` 5 N·m/rad).
- Damping: the padding and tissue are viscoelastic; a Kelvin-Voigt relaxation time of 10 ms
  (``C = K * damping_time``) gives 30 N·s/m, about 0.3 of critical damping for a segment of
  1-2 kg on the 3 kN/m spring (tissue loss factors of 0.2-0.5 at 1-10 Hz are the common
  figure for soft tissue).

Limits (:class:`CuffLimits`): ISO/TS 15066:2016, Annex A, body-region limits for collaborative
industrial robots: upper arm 150 N quasi-static, 300 N transient; forearm 160 N and 320 N. The
standard is written for industrial robots. IEC 80601-2-78:2019, which does cover rehabilitation
robots (upper-limb exoskeletons included), is risk-based and publishes no force values: these
figures are the nearest published ones, hence parameters. A force above the quasi-static limit
for longer than :attr:`CuffLimits.quasi_static_duration` (0.5 s, the transient contact bound
of ISO/TS 15066) is a quasi-static exceedance; any sample above the transient limit is a
transient exceedance.

Integration (stability). The cuff forces are explicit: evaluated at the start of the step and
again at its midpoint before the second ``aba`` (explicit midpoint, second order). The stiffest
cuff mode is bounded in ``tests/test_cuffs.py`` from the generalised eigenvalues of the cuffs'
joint-space stiffness ``sum J^T K J`` against the two-chain mass matrix (exoskeleton links
free, the worst case): omega_max is 86 rad/s at the donning posture and at most 94 rad/s over
30 random postures for the default body, omega_max h = 0.094 at 1 ms. Explicit midpoint on
an undamped oscillator grows by (omega h)^4 / 8 = 1e-5 per step; the padding's damping is
stiffness-proportional (C = K * damping_time), zeta = omega * damping_time / 2 = 0.47 for that
mode, and removes zeta omega h = 0.044 per step: no implicit treatment and no substeps are
needed at 1 ms (at 5 ms, omega h = 0.47: growth 6e-3 per step against 0.22 removed, still
stable). Measured: undamped cuffs keep the total energy within 3.5e-5 of the peak kinetic
energy over 0.5 s (``tests/test_cuffs.py``). The VSA springs stay implicit (simulator module
docstring).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from exo_vsa._numba import njit
from exo_vsa.validation import check_finite_fields


@dataclass(frozen=True)
class CuffParams:
    """Stiffness and damping of each cuff (module docstring for the reasoning).

    Attributes:
        translational_stiffness: K_t [N/m], every direction. Default 3000.
        tilt_stiffness: Rotational stiffness about the axes normal to the segment [N·m/rad].
            Default 2.0.
        torsion_stiffness: About the segment's long axis [N·m/rad]. Default 5.0.
        damping_time: C = K * damping_time for every component [s]. Default 0.01.
    """

    translational_stiffness: float = 3000.0
    tilt_stiffness: float = 2.0
    torsion_stiffness: float = 5.0
    damping_time: float = 0.01

    def __post_init__(self) -> None:
        check_finite_fields(
            self,
            0.0,
            ("translational_stiffness", "tilt_stiffness", "torsion_stiffness", "damping_time"),
            positive=("translational_stiffness",),
        )

    def pack(self) -> np.ndarray:
        """``(k_t, k_tilt, k_torsion, c_t, c_tilt, c_torsion)`` for the compiled kernel."""
        k = (self.translational_stiffness, self.tilt_stiffness, self.torsion_stiffness)
        return np.array([*k, *(value * self.damping_time for value in k)])


@dataclass(frozen=True)
class CuffLimits:
    """Body-region force limits of the cuffs (ISO/TS 15066:2016 Annex A; module docstring).

    Attributes:
        quasi_static: Cuff name -> quasi-static limit [N]. Default upper arm 150, forearm 160.
        transient: Cuff name -> transient limit [N]. Default upper arm 300, forearm 320.
        quasi_static_duration: A force above the quasi-static limit for longer than this is an
            exceedance [s]. Default 0.5.
    """

    quasi_static: tuple[tuple[str, float], ...] = (("upper_arm", 150.0), ("forearm", 160.0))
    transient: tuple[tuple[str, float], ...] = (("upper_arm", 300.0), ("forearm", 320.0))
    quasi_static_duration: float = 0.5

    def __post_init__(self) -> None:
        check_finite_fields(self, 0.0, ("quasi_static_duration",))
        for name in ("quasi_static", "transient"):
            for cuff, value in getattr(self, name):
                if not (isinstance(cuff, str) and math.isfinite(value) and value > 0.0):
                    from exo_vsa.exceptions import ParameterError

                    raise ParameterError(name, (cuff, value), "(cuff name, limit > 0 N) pairs")

    def check(self, cuffs: tuple[str, ...], force: np.ndarray, dt: float) -> dict[str, object]:
        """Peaks and exceedances of a run's cuff forces.

        Args:
            cuffs: Cuff names, one per column of ``force``.
            force: Force magnitudes [N], (N, n_cuffs) (NaN: not simulated).
            dt: Sample period [s].

        Returns:
            ``cuff_force_peak_N`` (cuff -> N), ``cuff_force_limit_exceeded`` (bool), and the
            details ``cuff_quasi_static_exceeded_s`` (cuff -> longest time above the
            quasi-static limit [s]) and ``cuff_transient_exceeded`` (cuff -> bool).
        """
        quasi, transient = dict(self.quasi_static), dict(self.transient)
        peak, longest, spikes = {}, {}, {}
        for c, cuff in enumerate(cuffs):
            column = np.nan_to_num(force[:, c], nan=0.0)
            peak[cuff] = float(column.max()) if column.size else 0.0
            above = column > quasi.get(cuff, math.inf)
            longest[cuff] = _longest_run(above) * dt
            spikes[cuff] = bool((column > transient.get(cuff, math.inf)).any())
        exceeded = any(spikes.values()) or any(
            run > self.quasi_static_duration for run in longest.values()
        )
        return {
            "cuff_force_peak_N": peak,
            "cuff_force_limit_exceeded": bool(exceeded),
            "cuff_quasi_static_exceeded_s": longest,
            "cuff_transient_exceeded": spikes,
        }


def _longest_run(flags: np.ndarray) -> int:
    """Length of the longest run of True samples."""
    if not flags.any():
        return 0
    padded = np.concatenate(([0], flags.astype(np.int8), [0]))
    edges = np.flatnonzero(np.diff(padded))
    return int((edges[1::2] - edges[::2]).max())


@njit(cache=True)
def _log3(r) -> tuple[float, float, float]:  # noqa: ANN001
    """Rotation vector of a rotation matrix [rad] (the inverse of Rodrigues' formula)."""
    cos_angle = min(1.0, max(-1.0, 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)))
    angle = math.acos(cos_angle)
    sin_angle = math.sin(angle)
    scale = 0.5 if sin_angle < 1e-9 else 0.5 * angle / sin_angle
    return (
        scale * (r[2, 1] - r[1, 2]),
        scale * (r[0, 2] - r[2, 0]),
        scale * (r[1, 0] - r[0, 1]),
    )


@njit(cache=True)
def cuff_wrenches(params, pose, jacobian, v, tau, wrench) -> None:  # noqa: ANN001
    """The cuffs' wrenches on the arm and their joint torques (module docstring's law).

    Args:
        params: :meth:`CuffParams.pack` (6,).
        pose: Frame placements in the world, homogeneous [m] (4, 4) each, 2 n_cuffs of them (a
            tuple or an array): exoskeleton cuffs, then skin patches, as Pinocchio returns
            them.
        jacobian: Frame Jacobians (6, nv) each, ``LOCAL_WORLD_ALIGNED``, same order.
        v: Generalised velocity (nv,) [rad/s].
        tau: Joint torques (nv,) [N·m]; overwritten with the cuffs' share.
        wrench: (n_cuffs, 6): the force [N] and moment [N·m] on the arm, world frame (written).
    """
    n_cuffs = wrench.shape[0]
    nv = v.shape[0]
    k_t, k_tilt, k_twist, c_t, c_tilt, c_twist = (
        params[0],
        params[1],
        params[2],
        params[3],
        params[4],
        params[5],
    )
    for r in range(nv):
        tau[r] = 0.0
    twist = np.empty(6)
    local = np.empty(3)
    moment = np.empty(3)
    relative = np.empty((3, 3))
    for c in range(n_cuffs):
        pe, pa = pose[c], pose[n_cuffs + c]
        je, ja = jacobian[c], jacobian[n_cuffs + c]
        for i in range(6):
            value = 0.0
            for r in range(nv):
                value += (je[i, r] - ja[i, r]) * v[r]
            twist[i] = value  # cuff's twist relative to the patch (world axes)
        for i in range(3):
            wrench[c, i] = k_t * (pe[i, 3] - pa[i, 3]) + c_t * twist[i]
        for i in range(3):  # R_a^T R_e
            for j in range(3):
                value = 0.0
                for m in range(3):
                    value += pa[m, i] * pe[m, j]
                relative[i, j] = value
        phi = _log3(relative)
        for i in range(3):  # relative angular velocity in the patch frame
            value = 0.0
            for m in range(3):
                value += pa[m, i] * twist[3 + m]
            local[i] = value
        moment[0] = k_tilt * phi[0] + c_tilt * local[0]
        moment[1] = k_tilt * phi[1] + c_tilt * local[1]
        moment[2] = k_twist * phi[2] + c_twist * local[2]
        for i in range(3):  # back to world axes
            value = 0.0
            for m in range(3):
                value += pa[i, m] * moment[m]
            wrench[c, 3 + i] = value
        for r in range(nv):
            value = 0.0
            for i in range(6):
                value += (ja[i, r] - je[i, r]) * wrench[c, i]
            tau[r] += value


@njit(cache=True)
def joint_stiffness(jacobians, columns, translational: float, rotational: float, out) -> None:  # noqa: ANN001
    """``out`` (n, n) [N·m/rad]: ``sum_c J_c^T diag(K_t I3, K_r I3) J_c`` over the frame
    Jacobians ``jacobians`` (n_cuffs, 6, nv) (``LOCAL_WORLD_ALIGNED``), restricted to the
    velocity indices ``columns`` (n,), with ``translational`` K_t [N/m] and ``rotational``
    K_r [N·m/rad]."""
    n = columns.shape[0]
    for i in range(n):
        for j in range(n):
            total = 0.0
            for c in range(jacobians.shape[0]):
                for k in range(6):
                    gain = translational if k < 3 else rotational
                    total += gain * jacobians[c, k, columns[i]] * jacobians[c, k, columns[j]]
            out[i, j] = total


_joint_jacobians, _placement = pin.computeJointJacobians, pin.updateFramePlacement
_frame_jacobian, _WORLD_ALIGNED = pin.getFrameJacobian, pin.LOCAL_WORLD_ALIGNED


class CuffBank:
    """The cuffs of one run: Pinocchio's frame quantities in, the joint torques out.

    Args:
        model: The two-chain Pinocchio model (:class:`~exo_vsa.robot.coupling.CoupledModel`).
        exo_frames: Frame ids of the exoskeleton's cuffs.
        arm_frames: Frame ids of the skin patches, same order.
        params: The cuffs' stiffness and damping.

    Attributes:
        tau: The cuffs' joint torques of the last evaluation (nv,) [N·m].
        wrench: The force and moment on the arm at each cuff (n_cuffs, 6) [N, N·m], world frame.
    """

    def __init__(
        self,
        model: pin.Model,
        exo_frames: tuple[int, ...],
        arm_frames: tuple[int, ...],
        params: CuffParams,
    ) -> None:
        self.model, self.data = model, model.createData()
        self.frames = (*exo_frames, *arm_frames)
        self.params = params.pack()
        self.tau = np.zeros(model.nv)
        self.wrench = np.zeros((len(exo_frames), 6))

    def evaluate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The cuffs' joint torques at ``(q, v)`` [N·m] (:attr:`tau`, also :attr:`wrench`).
        Pinocchio's placements and Jacobians go to the kernel as it returns them (tuples of
        arrays: no copies into a stacked buffer, 1.6 us a tick)."""
        model, data, frames = self.model, self.data, self.frames
        _joint_jacobians(model, data, q)  # (forward kinematics included)
        # one frame's placement, one conversion: data.oMf element access costs ~8 us each
        pose = tuple([_placement(model, data, frame).homogeneous for frame in frames])
        jacobian = tuple([_frame_jacobian(model, data, frame, _WORLD_ALIGNED) for frame in frames])
        cuff_wrenches(self.params, pose, jacobian, v, self.tau, self.wrench)
        return self.tau

    def energy(self, q: np.ndarray, params: CuffParams) -> float:
        """Elastic energy stored in the cuffs at ``q`` [J] (the energy-balance tests)."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, q)
        n = len(self.frames) // 2
        total = 0.0
        for c in range(n):
            exo, arm = data.oMf[self.frames[c]], data.oMf[self.frames[n + c]]
            offset = exo.translation - arm.translation
            phi = pin.log3(arm.rotation.T @ exo.rotation)
            total += 0.5 * params.translational_stiffness * float(offset @ offset)
            total += 0.5 * params.tilt_stiffness * float(phi[0] ** 2 + phi[1] ** 2)
            total += 0.5 * params.torsion_stiffness * float(phi[2] ** 2)
        return total


__all__ = ["CuffBank", "CuffLimits", "CuffParams", "cuff_wrenches", "joint_stiffness"]
