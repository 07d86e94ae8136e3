"""Damped least-squares inverse kinematics of the hand position (Pinocchio Jacobians).

Used at task setup to turn hand paths into joint references; never per tick.
"""

from __future__ import annotations

import inspect
import math
from typing import Any

import numpy as np
import pinocchio as pin

from exo_vsa.exceptions import ExoVsaError, ParameterError


class IKError(ExoVsaError):
    """Inverse kinematics did not reach a hand target within tolerance.

    Attributes:
        target: The hand position asked for [m], (3,).
        error: Remaining distance [m].
        iterations: Iterations spent.
    """

    def __init__(self, target: np.ndarray, error: float, iterations: int) -> None:
        self.target = np.asarray(target, dtype=float)
        self.error = float(error)
        self.iterations = iterations
        super().__init__(
            f"IK missed hand target {self.target.tolist()} m by {error:.3g} m after "
            f"{iterations} iterations (out of reach or blocked by the joint limits)"
        )


def solve_hand_ik(
    exo: Any,
    target: np.ndarray,
    q_start: np.ndarray,
    tolerance: float = 1e-7,
    damping: float = 1e-3,
    max_iterations: int = 200,
    limit_margin: float = 0.02,
    data: Any | None = None,
) -> np.ndarray:
    """Joint configuration placing the hand frame at ``target``.

    Levenberg-Marquardt / damped least squares on the hand's linear Jacobian
    (``pin.computeFrameJacobian``, LOCAL_WORLD_ALIGNED): ``dq = J^T (J J^T + lambda^2 I)^-1 e``,
    each iterate clamped ``limit_margin`` inside the joint limits.

    Args:
        exo: The ``ExoModel``.
        target: Hand position in the world frame [m], (3,).
        q_start: Initial guess [rad], (nq,).
        tolerance: Position error accepted [m].
        damping: lambda [m].
        max_iterations: Iteration cap.
        limit_margin: Distance kept from the joint limits [rad].
        data: A ``pin.Data`` of ``exo.model`` to work in (default: a new one; a path of many
            targets shares one, :func:`hand_path_ik`).

    Raises:
        ParameterError: Bad target or start.
        IKError: The target was not reached.
    """
    target = np.asarray(target, dtype=float)
    if target.shape != (3,) or not np.isfinite(target).all():
        raise ParameterError("target", target, "a finite (3,) hand position [m]")
    model = exo.model
    data = model.createData() if data is None else data
    q = np.array(q_start, dtype=float)
    if q.shape != (model.nq,) or not np.isfinite(q).all():
        raise ParameterError("q_start", q, f"a finite ({model.nq},) configuration [rad]")
    lower = np.asarray(exo.lower) + limit_margin
    upper = np.asarray(exo.upper) - limit_margin
    return _iterate(
        exo,
        data,
        target,
        np.clip(q, lower, upper),
        (lower, upper),
        tolerance,
        damping,
        max_iterations,
    )


def _iterate(
    exo: Any,
    data: Any,
    target: np.ndarray,
    q: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
    tolerance: float,
    damping: float,
    max_iterations: int,
) -> np.ndarray:
    """The damped least-squares iterations of :func:`solve_hand_ik` from ``q`` (checked and
    inside ``bounds``)."""
    model, frame = exo.model, exo.hand_frame_id
    lower, upper = bounds
    regulariser = damping**2 * np.eye(3)
    error = np.inf
    for _ in range(max_iterations):
        pin.forwardKinematics(model, data, q)
        residual = target - pin.updateFramePlacement(model, data, frame).translation
        error = math.sqrt(float(residual @ residual))
        if error < tolerance:
            return q
        jacobian = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + regulariser, residual)
        q = np.clip(q + step, lower, upper)
    raise IKError(target, error, max_iterations)


def hand_path_ik(exo: Any, path: np.ndarray, q_start: np.ndarray, **kwargs: Any) -> np.ndarray:
    """Joint configurations (N, nq) [rad] for a hand path (N, 3) [m], each warm-started from
    the previous one (so the branch stays continuous). Keyword arguments go to
    :func:`solve_hand_ik`."""
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 3:
        raise ParameterError("path", path.shape, "(N, 3) hand positions [m]")
    if not np.isfinite(path).all():
        raise ParameterError("path", path, "finite hand positions [m]")
    out = np.empty((path.shape[0], exo.model.nq))
    if path.shape[0] == 0:
        return out
    kwargs.pop("data", None)  # the path has its own workspace
    data = exo.model.createData()  # one workspace for the path (15 us to create one)
    q = solve_hand_ik(exo, path[0], q_start, data=data, **kwargs)
    out[0] = q
    options = {**_DEFAULTS, **kwargs}
    margin = options.pop("limit_margin")
    bounds = (np.asarray(exo.lower) + margin, np.asarray(exo.upper) - margin)
    for i in range(1, path.shape[0]):
        q = _iterate(exo, data, path[i], q, bounds, **options)
        out[i] = q
    return out


#: :func:`solve_hand_ik`'s defaults (read from its signature), shared by :func:`hand_path_ik`.
_DEFAULTS: dict[str, Any] = {
    name: parameter.default
    for name, parameter in inspect.signature(solve_hand_ik).parameters.items()
    if name in ("tolerance", "damping", "max_iterations", "limit_margin")
}
