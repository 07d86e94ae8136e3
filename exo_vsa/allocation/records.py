"""Named records the allocator's compiled kernels read (:mod:`exo_vsa.allocation.kernel`).

- :data:`JOINT`: per-joint allocator data, one record per actuated joint: constants set once
  (rate limit, compliance range, where the joint's entries sit in OSQP's CSC data), the
  per-target joint-stiffness goal, and per-solve values and scratch.
- :data:`SETTINGS`: one record of per-solve settings (weights, envelope shrink, pivot range and
  the objective's constant).
- :func:`qp_dtype` (OSQP's data vectors and the small matrices of one solve) and
  :func:`command_dtype` (one solve's command) depend on the joint count: their array fields
  have a fixed shape per problem size.

:func:`pack_joints`, :func:`pack_settings` and :func:`pack_qp` are the only functions that map
the allocator's settings and the QP's layout to record fields.

The actuator constants come from :data:`~exo_vsa.actuator.records.ACTUATOR`, one record per
joint (:func:`~exo_vsa.actuator.records.pack_actuator`). SI units throughout: compliance
[rad/(N·m)], pivot [m], torque [N·m]; QP quantities are dimensionless.
"""

from __future__ import annotations

import math
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np

from exo_vsa._numba import record_dtype, records
from exo_vsa.actuator import laws
from exo_vsa.allocation.osqp_solver import INFINITY
from exo_vsa.allocation.problem import ROWS_PER_JOINT, TANGENT_ROWS, Layout, tangent_row
from exo_vsa.exceptions import ParameterError

if TYPE_CHECKING:
    from exo_vsa.actuator import DSOVSAParams
    from exo_vsa.allocation.allocator import AllocatorSettings

_F = "f8"
_I = "i8"
#: Flags in a record's array fields (numba has no boolean nested arrays): 0 or 1, read back
#: with ``.view(bool)``.
_FLAG = "u1"

JOINT = record_dtype(
    [
        # constants (set once)
        ("pivot_step", _F),  # pivot travel per solve [m] (inf: no rate limit)
        ("compliance_min", _F),  # at pivot_max [rad/(N·m)]
        ("compliance_max", _F),  # at pivot_min [rad/(N·m)]
        # the tangent rows of the envelope (+tau, -tau): their rows of A, and where their
        # compliance slopes sit in A's CSC data
        ("stop_row", _I, (2,)),
        ("spring_row", _I, (2,)),
        ("stop_slope_at", _I, (2,)),
        ("spring_slope_at", _I, (2,)),
        ("diagonal_at", _I),  # position of the compliance diagonal in P's data
        # per target
        ("joint_weight", _F),  # joint-stiffness target weight [-]
        ("joint_stiffness", _F),  # joint-stiffness target [N·m/rad]
        ("nominal_given", _F),  # the target's nominal compliance [rad/(N·m)] (0: the rule)
        # per solve
        ("scale", _F),  # previous compliance c_prev: scale and linearisation point
        ("demand", _F),  # torque demand [N·m]
        ("compliance_low", _F),  # compliance box (range and rate limit) [rad/(N·m)]
        ("compliance_high", _F),
        ("symmetric_linear", _F),  # b2 of the stiffness-relative match [-]
        ("nominal", _F),  # this solve's nominal compliance of the log pull [rad/(N·m)]
        ("swivel_gradient", _F),  # d ln k_n / d xc_i at the linearisation point [-]
        ("stiffness_floor", _F),  # hybrid: spring >= active joint stiffness [N·m/rad] (0: none)
        ("headroom", _F),  # torque the envelope rows keep free for active torque [N·m]
        ("proximal_gain", _F),  # multiplier of the proximal weight (reversal damping) [-]
        ("last_step", _F),  # the last accepted solve's ln(c / c_prev) [-]
        ("w_soft", _F),  # regularisation weights of this solve [-]
        ("w_prox", _F),
        ("share", _F),  # scratch: share of the constrained compliance [-]
        ("curvature", _F),  # scratch: diagonal curvature of the match terms [-]
        ("linear", _F),  # scratch: linear term of the match terms [-]
    ]
)

SETTINGS = record_dtype(
    [
        ("cartesian_weight", _F),  # w_K [-]
        ("joint_target", _I),  # 1: the joint-stiffness target is active
        ("symmetric_weight", _F),  # w_S [-] (0: off)
        ("nominal_weight", _F),  # w_n of the log pull toward the nominal stiffness [-]
        ("swivel_weight", _F),  # weight of the swivel residual [-] (0: off this solve)
        ("swivel_residual", _F),  # ln(k_n / k_n,target) at the linearisation point [-]
        ("swivel_target", _F),  # the target's swivel stiffness [N·m/rad] (0: no swivel term)
        ("swivel_gain", _F),  # the target's swivel weight [-]
        ("softness_weight", _F),  # w_s [-]
        ("proximal_weight", _F),  # w_p [-]
        ("torque_weight", _F),  # w_tau TORQUE_PRIORITY [-]
        ("shrink", _F),  # envelope_use (1 - envelope_margin) [-]
        ("pivot_min", _F),  # pivot range [m]
        ("pivot_max", _F),
        ("target_constant", _F),  # the target's objective constant [-]
        ("symmetric_constant", _F),  # this solve's stiffness-relative constant [-]
        ("constant", _F),  # this solve's objective constant [-] (written by ``fill``)
    ]
)


def compliance_block(n: int) -> int:
    """Entries of the upper triangle of the (n, n) compliance block of P."""
    return n * (n + 1) // 2


@cache
def qp_dtype(n: int) -> np.dtype:
    """OSQP's data for ``n`` joints: ``px`` (P's upper triangle, CSC data), ``q``, ``ax`` (A's
    CSC data), ``l``, ``u``; the compliance block's (row, column) in P's CSC order; the Gram
    matrix and the stiffness-relative curvature (n, n) of the solve."""
    block, rows = compliance_block(n), ROWS_PER_JOINT * n
    return record_dtype(
        [
            ("px", _F, (block + n,)),
            ("q", _F, (2 * n,)),
            ("ax", _F, (2 * n + TANGENT_ROWS * 2 * n,)),
            ("l", _F, (rows,)),
            ("u", _F, (rows,)),
            ("pair_row", _I, (block,)),
            ("pair_column", _I, (block,)),
            ("gram", _F, (n, n)),  # (K^1/2 J)^T (K^1/2 J) [N·m/rad]
            ("symmetric_hessian", _F, (n, n)),  # H2 of the stiffness-relative match [-]
            ("projector", _F, (3, 3)),  # onto the range of K_d (per target) [-]
        ]
    )


#: What one compiled solve reports (:func:`exo_vsa.allocation.kernel.solve`, one record).
SOLVE_RESULT = record_dtype(
    [
        ("code", "i8"),  # OSQP's first non-zero exit code, or 0
        ("stage", "i8"),  # the call that gave it: 0 update, 1 warm start, 2 solve
        ("status", "i8"),  # OSQP's status value (read whenever the solve ran), else 0
        ("iterations", "i8"),
        ("osqp_objective", _F),  # OSQP's 1/2 x^T P x + q^T x [-]
        ("update_time", _F),  # OSQP's own [s]
        ("solve_time", _F),  # OSQP's own [s]
        ("accepted", "i8"),  # 1: the solution was used (else the safe command)
        ("objective", _F),  # the reported objective [-] (NaN for the safe command)
        ("conditioned", "i8"),  # 1: the command's Cartesian stiffness was written
    ]
)


@cache
def command_dtype(n: int) -> np.dtype:
    """One solve's command for ``n`` joints (the arrays of an ``Allocation``)."""
    return record_dtype(
        [
            ("compliance", _F, (n,)),  # [rad/(N·m)]
            ("stiffness", _F, (n,)),  # [N·m/rad]
            ("torque", _F, (n,)),  # [N·m]
            ("pivot", _F, (n,)),  # [m]
            ("torque_demand", _F, (n,)),  # [N·m]
            ("envelope", _F, (n,)),  # true envelope at the compliance [N·m]
            ("torque_cut", _FLAG, (n,)),
            ("envelope_corrected", _FLAG, (n,)),
            ("rate_limited", _FLAG, (n,)),
            ("cartesian_compliance", _F, (3, 3)),  # [m/N]
            ("cartesian_stiffness", _F, (3, 3)),  # [N/m]
        ]
    )


def pack_joints(
    params: tuple[DSOVSAParams, ...], actuators: Any, settings: AllocatorSettings, lay: Layout
) -> Any:
    """The :data:`JOINT` records of the joints of ``params`` (ACTUATOR records ``actuators``):
    the constants (rate limit, compliance range, CSC positions); the rest is zero."""
    n = len(params)
    joints = records(JOINT, n)
    for i, (p, a) in enumerate(zip(params, actuators, strict=True)):
        if not settings.pivot_max < p.stroke:
            raise ParameterError(
                "pivot_max", settings.pivot_max, f"< stroke {p.stroke} m of actuator {i}"
            )
        rate = settings.pivot_rate or p.stroke / p.stiffness_variation_time  # [m/s]
        joints["pivot_step"][i] = rate * settings.period if settings.rate_limit else math.inf
        joints["compliance_min"][i] = laws.compliance(a, settings.pivot_max)
        joints["compliance_max"][i] = laws.compliance(a, settings.pivot_min)
        joints["diagonal_at"][i] = lay.p_position(i, i)
        for piece, row_field, slope_field in (
            (0, "stop_row", "stop_slope_at"),
            (1, "spring_row", "spring_slope_at"),
        ):
            rows = [tangent_row(n, i, piece, side) for side in range(2)]
            joints[row_field][i] = rows
            joints[slope_field][i] = [lay.a_position(row, i) for row in rows]
    return joints


def pack_settings(settings: AllocatorSettings) -> Any:
    """The :data:`SETTINGS` record of ``settings`` (per-target fields filled by the solve), as
    a one-record array."""
    array = records(SETTINGS, 1)
    s = array[0]
    s["symmetric_weight"] = settings.symmetric_weight
    s["softness_weight"] = settings.softness_weight
    s["proximal_weight"] = settings.proximal_weight
    s["torque_weight"] = math.nan  # no target loaded yet
    s["shrink"] = settings.shrink
    s["pivot_min"] = settings.pivot_min
    s["pivot_max"] = settings.pivot_max
    return array


def pack_qp(lay: Layout, settings: AllocatorSettings) -> Any:
    """OSQP's buffers (a one-record array) with the values no solve changes: A's ±1 entries,
    the torque box and the absent lower bounds of the tangent rows."""
    n = lay.n
    qp = records(qp_dtype(n), 1)
    block = compliance_block(n)
    qp["pair_row"][0] = lay.p_rows[:block]
    qp["pair_column"][0] = lay.p_columns[:block]
    qp["ax"][0] = lay.a_values()
    qp["l"][0] = -INFINITY
    qp["l"][0, n : 2 * n] = -settings.shrink  # nominal torque, same headroom as the envelope
    qp["u"][0, n : 2 * n] = settings.shrink
    return qp


__all__ = [
    "JOINT",
    "SETTINGS",
    "command_dtype",
    "compliance_block",
    "pack_joints",
    "pack_qp",
    "pack_settings",
    "qp_dtype",
]
