"""Variable stiffness mechanism (VSM) of the DSO-VSA: pure functions of the pivot position.

The lever pivot slides along a straight stroke [0, l_t] driven by a Cardan (hypocycloid) pair.
At pivot 0 the output is decoupled from the springs (zero stiffness); at l_t it is rigid.
Everything is SI: pivot [m], angles [rad], stiffness [N·m/rad], torque [N·m], energy [J].
Reference: ``shared/reference/dso-vsa-model.md`` section 3.

Sign convention: the deflection is ``theta_tau = theta_o - theta_pos`` (output link relative to
the internal gear) and the spring torque acting on the output link is
``-stiffness * theta_tau``. Functions here return magnitudes (envelopes), never signed torques.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import lru_cache
from typing import Any

import numpy as np

from exo_vsa.actuator import laws
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.actuator.records import pack_actuator
from exo_vsa.exceptions import ParameterError
from exo_vsa.validation import ArrayLike, checked, like_input


@lru_cache(maxsize=64)
def _record(params: DSOVSAParams) -> Any:
    """The :data:`~exo_vsa.actuator.records.ACTUATOR` record the laws read (cached per
    parameter set: the dataclass is frozen)."""
    return pack_actuator(params)


def _map(law: Callable[..., float], params: DSOVSAParams, values: np.ndarray) -> np.ndarray:
    """Apply a compiled scalar law element-wise (the laws have one home: :mod:`laws`)."""
    record = _record(params)
    flat = values.ravel()
    out = np.empty(flat.shape)
    for k in range(flat.size):
        out[k] = law(record, float(flat[k]))
    return out.reshape(values.shape)


def _pivot(params: DSOVSAParams, pivot: ArrayLike) -> np.ndarray:
    return checked("pivot", pivot, 0.0, params.stroke, "m")


def stiffness(params: DSOVSAParams, pivot: ArrayLike) -> ArrayLike:
    r"""Output stiffness [N·m/rad] at a pivot position [m] (:func:`laws.stiffness`).

    :math:`\delta = r_\tau^2 k_s \left(\frac{l_s}{l_t - l_s}\right)^2` (DSO-VSA stiffness law).
    The stiffness does not depend on the deflection. ``pivot = 0`` gives 0; the rigid end
    ``pivot = l_t`` gives ``inf`` (documented: the lever locks the output to the internal gear).

    Raises:
        ParameterError: If a pivot is NaN or outside [0, l_t].
    """
    return like_input(pivot, _map(laws.stiffness, params, _pivot(params, pivot)))


def pivot_for_stiffness(params: DSOVSAParams, stiffness_value: ArrayLike) -> ArrayLike:
    r"""Pivot position [m] giving a stiffness [N·m/rad]; inverse of :func:`stiffness`
    (:func:`laws.pivot_for_stiffness`).

    :math:`l_s = l_t / (1 + \sqrt{r_\tau^2 k_s / \delta})`; ``inf`` maps to the rigid end
    ``l_t``.

    Raises:
        ParameterError: If a stiffness is NaN or negative.
    """
    target = checked("stiffness", stiffness_value, 0.0, math.inf, "N·m/rad")
    return like_input(stiffness_value, _map(laws.pivot_for_stiffness, params, target))


def pivot_from_angle(params: DSOVSAParams, theta_pivot: ArrayLike) -> ArrayLike:
    r"""Pivot position [m] from the pivot gear's revolution angle [rad] in [0, pi].

    Hypocycloid (Cardan) pair: :math:`l_s = R_0 (1 - \cos\theta_{pivot})`.

    Raises:
        ParameterError: If an angle is NaN or outside [0, pi].
    """
    angle = checked("theta_pivot", theta_pivot, 0.0, math.pi, "rad")
    return like_input(theta_pivot, _map(laws.pivot_of_angle, params, angle))


def angle_from_pivot(params: DSOVSAParams, pivot: ArrayLike) -> ArrayLike:
    r"""Pivot gear angle [rad] in [0, pi] for a pivot position [m]; inverse of
    :func:`pivot_from_angle`: :math:`\theta_{pivot} = \arccos(1 - l_s / R_0)`.

    Raises:
        ParameterError: If a pivot is NaN or outside [0, l_t].
    """
    return like_input(pivot, _map(laws.angle_of_pivot, params, _pivot(params, pivot)))


def crossover_pivot(params: DSOVSAParams) -> float:
    r"""Pivot [m] where the spring's travel starts to bind the deflection (about 26 mm).

    Solves :math:`h_{s,max} (l_t - l_s) / (r_\tau l_s) = \theta_{mech}`.
    """
    h, theta = params.spring_max_compression, params.max_deflection_mech
    return h * params.stroke / (h + params.output_radius * theta)


def max_deflection(params: DSOVSAParams, pivot: ArrayLike) -> ArrayLike:
    r"""Largest deflection magnitude [rad] at a pivot position [m] (:func:`laws.spring_travel`).

    :math:`\theta_{\tau,max} = \min(\theta_{mech}, h_{s,max} (l_t - l_s) / (r_\tau l_s))`:
    the 30 deg mechanical stop binds below the crossover pivot, the spring's travel above it.
    At ``pivot = 0`` it is the mechanical stop; at the rigid end it is 0.

    Raises:
        ParameterError: If a pivot is NaN or outside [0, l_t].
    """
    return like_input(pivot, _map(laws.spring_travel, params, _pivot(params, pivot)))


def _envelope_at_pivot(record: Any, lever: float) -> float:
    return laws.torque_envelope(record, laws.stiffness(record, lever))


def max_torque(params: DSOVSAParams, pivot: ArrayLike) -> ArrayLike:
    """Torque magnitude [N·m] the actuator can hold at a pivot position [m]
    (:func:`laws.torque_envelope` at :func:`stiffness`).

    Spring envelope ``stiffness * max_deflection`` capped by ``nominal_torque`` (the motors'
    continuous torque). At ``pivot = 0`` it is 0; at the rigid end it is the nominal torque.

    Raises:
        ParameterError: If a pivot is NaN or outside [0, l_t].
    """
    return like_input(pivot, _map(_envelope_at_pivot, params, _pivot(params, pivot)))


def elastic_energy(params: DSOVSAParams, pivot: ArrayLike, deflection: ArrayLike) -> ArrayLike:
    r"""Elastic energy [J] stored at a pivot position [m] and deflection [rad].

    :math:`E = \tfrac12 \delta \theta_\tau^2` (stiffness independent of deflection). At the
    rigid end the only admissible deflection is 0 and the energy is 0.

    Raises:
        ParameterError: If a pivot is invalid, or a deflection is NaN or beyond
            :func:`max_deflection` (the spring cannot store more than its travel allows).
    """
    lever = _pivot(params, pivot)
    bound = np.asarray(max_deflection(params, lever))
    angle = np.asarray(deflection, dtype=float)
    limit = np.broadcast_to(bound * (1.0 + 1e-12), np.broadcast(lever, angle).shape)
    if np.isnan(angle).any() or (np.abs(angle) > limit).any():
        bad = np.broadcast_to(angle, limit.shape)[~(np.abs(angle) <= limit)].ravel()[0]
        raise ParameterError("deflection", float(bad), "|deflection| <= max_deflection(pivot) rad")
    inner = lever < params.stroke
    safe = np.where(inner, lever, 0.0)
    energy = 0.5 * np.asarray(stiffness(params, safe)) * angle**2
    result = np.where(inner, energy, 0.0)
    if np.ndim(pivot) == 0 and np.ndim(deflection) == 0:
        return float(result)
    return result


def stiffness_for_torque(params: DSOVSAParams, torque: ArrayLike) -> ArrayLike:
    r"""Lowest stiffness [N·m/rad] whose envelope holds a torque magnitude [N·m]
    (:func:`laws.stiffness_for_torque`).

    Inverse of :func:`max_torque` in closed form: the envelope is
    :math:`\min(\delta\theta_{mech}, h_{s,max}\sqrt{k_s\delta})`, so
    :math:`\delta = \max(\tau/\theta_{mech}, \tau^2/(h_{s,max}^2 k_s))`. Torques above the
    nominal torque cannot be held at any stiffness.

    Raises:
        ParameterError: If a torque is NaN, negative or above ``nominal_torque``.
    """
    value = checked("torque", torque, 0.0, params.nominal_torque, "N·m")
    return like_input(torque, _map(laws.stiffness_for_torque, params, value))
