r"""How far a rendered hand stiffness is from the one asked for, in log (relative) terms.

Two measures of the miss of an achieved stiffness K_x against a target K_d (both 3x3 [N/m]):

- :func:`worst_axis_miss`: ``max_i |ln lambda_i|`` over the eigenvalues of
  :math:`K_d^{-1/2} K_x K_d^{-1/2}` (the target's free directions left out). Invariant to units
  and to the target's scale, and x2 too stiff counts as x2 too soft.
- :func:`axis_misses`: the per-axis miss along the target's principal axes ``a_i``,
  :math:`|\ln(a_i^T K_x a_i / \lambda_{d,i})|`, the quantity ``metrics.json`` reports
  (``cartesian_stiffness_log_error_*``).

K_x here is the joint springs' hand stiffness ``(J K_q^-1 J^T)^-1``; the gravity stiffness
``-dg/dq`` is reported beside it (:func:`gravity_stiffness`), not in it.
"""

from __future__ import annotations

import numpy as np

#: Eigenvalues of K_d below this fraction of the largest are free directions.
FREE_FRACTION = 1e-9


def _constrained(asked: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues [N/m] and unit axes (columns) of the target's constrained directions."""
    eigenvalues, axes = np.linalg.eigh(0.5 * (asked + asked.T))
    keep = eigenvalues > FREE_FRACTION * max(float(eigenvalues.max()), 1e-300)
    return eigenvalues[keep], axes[:, keep]


def axis_misses(asked: np.ndarray, achieved: np.ndarray) -> np.ndarray:
    """Per constrained principal axis of ``asked``: ``|ln(a^T K_x a / lambda)|`` [-] (0 to 3
    values; none for a zero target or a non-finite ``achieved``)."""
    eigenvalues, axes = _constrained(asked)
    if not np.isfinite(achieved).all() or eigenvalues.size == 0:
        return np.zeros(0)
    along = np.einsum("ki,kl,li->i", axes, achieved, axes)
    return np.abs(np.log(np.maximum(along, 1e-300) / eigenvalues))


def axis_misses_of_solves(asked: np.ndarray, achieved: np.ndarray) -> np.ndarray:
    """:func:`axis_misses` of N solves at once, concatenated in solve order [-]: ``asked`` and
    ``achieved`` (N, 3, 3) [N/m]; a solve with a non-finite ``asked`` or ``achieved`` gives
    none (as :func:`axis_misses` does for the latter)."""
    asked, achieved = np.asarray(asked, dtype=float), np.asarray(achieved, dtype=float)
    usable = np.isfinite(asked).all(axis=(1, 2)) & np.isfinite(achieved).all(axis=(1, 2))
    asked, achieved = asked[usable], achieved[usable]
    eigenvalues, axes = np.linalg.eigh(0.5 * (asked + np.swapaxes(asked, 1, 2)))
    largest = np.maximum(eigenvalues.max(axis=1, initial=0.0), 1e-300)[:, None]
    keep = eigenvalues > FREE_FRACTION * largest
    along = np.einsum("nki,nkl,nli->ni", axes, achieved, axes)
    with np.errstate(divide="ignore", invalid="ignore"):
        misses = np.abs(np.log(np.maximum(along, 1e-300) / eigenvalues))
    return misses[keep]  # type: ignore[no-any-return]


def worst_axis_miss(asked: np.ndarray, achieved: np.ndarray) -> float:
    """``max |ln lambda|`` of the target-relative stiffness over the constrained directions
    [-] (0 for a zero target)."""
    eigenvalues, axes = _constrained(asked)
    if eigenvalues.size == 0:
        return 0.0
    root_inverse = axes / np.sqrt(eigenvalues)  # K_d^-1/2 on the constrained range
    relative = root_inverse.T @ achieved @ root_inverse
    return float(np.abs(np.log(np.maximum(np.linalg.eigvalsh(relative), 1e-300))).max())


def gravity_stiffness(model: object, data: object, q: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """``-dg/dq`` [N·m/rad] (nv, nv) at ``q`` by central differences of Pinocchio's
    generalised gravity (the posture's own stiffness, reported beside the springs')."""
    import pinocchio as pin

    q = np.asarray(q, dtype=float)
    out = np.empty((len(q), len(q)))
    for k in range(len(q)):
        plus, minus = q.copy(), q.copy()
        plus[k] += step
        minus[k] -= step
        difference = pin.computeGeneralizedGravity(
            model, data, plus
        ) - pin.computeGeneralizedGravity(model, data, minus)
        out[:, k] = -difference / (2.0 * step)
    return out


__all__ = ["axis_misses", "axis_misses_of_solves", "gravity_stiffness", "worst_axis_miss"]
