r"""The DSO-VSA torque envelope written in compliance ``c = 1/stiffness`` [rad/(N·m)].

Reference section 8: the torque the spring can hold is

.. math:: \tau_{env}(c) = \min(\theta_{mech}/c,\; h_{s,max}\sqrt{k_s/c},\; \tau_{nom})

Three pieces, each convex and decreasing in c, joined by concave kinks, so the envelope itself is
not convex. The minimum of the tangents of *every* piece at a linearisation point ``c0`` lies
below the envelope everywhere (each tangent lies below its own convex piece): that gives linear
rows that are a conservative inner approximation, exact at ``c0``.

A consequence (a rate limit in disguise): the tangent of :math:`\theta_{mech}/c` reaches zero at
``c = 2 c0``, so with these rows the compliance can at most double per solve.
"""

from __future__ import annotations

import numpy as np

from exo_vsa.actuator import DSOVSAParams


def envelope_constants(params: tuple[DSOVSAParams, ...]) -> tuple[np.ndarray, ...]:
    """Per-joint constants ``(theta_mech [rad], h*sqrt(k_s) [N^0.5·m^0.5... ], tau_nom [N·m])``.

    ``h*sqrt(k_s)`` has unit N·m·rad^-1/2 when multiplied by ``1/sqrt(c)``; see
    :func:`true_envelope`.
    """
    theta = np.array([p.max_deflection_mech for p in params])
    spring = np.array([p.spring_max_compression * np.sqrt(p.spring_constant) for p in params])
    nominal = np.array([p.nominal_torque for p in params])
    return theta, spring, nominal


def true_envelope(
    compliance: np.ndarray, theta: np.ndarray, spring: np.ndarray, nominal: np.ndarray
) -> np.ndarray:
    """Torque magnitude [N·m] each joint can hold at compliance [rad/(N·m)] (c > 0)."""
    return np.minimum(np.minimum(theta / compliance, spring / np.sqrt(compliance)), nominal)


def tangent_rows(
    c0: np.ndarray, theta: np.ndarray, spring: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""Tangents of the two curved pieces at ``c0``: ``|tau| <= b_k - a_k c``.

    Piece 1: :math:`\theta/c \ge \theta (2 c_0 - c)/c_0^2`, so :math:`a_1 = \theta/c_0^2`,
    :math:`b_1 = 2\theta/c_0`. Piece 2: :math:`h\sqrt{k/c} \ge h\sqrt{k/c_0}(3c_0 - c)/(2c_0)`,
    so :math:`a_2 = h\sqrt{k}/(2 c_0^{3/2})`, :math:`b_2 = 1.5 h\sqrt{k/c_0}`.

    Returns:
        ``(a_1, b_1, a_2, b_2)``: slopes [N·m per rad/(N·m)] and intercepts [N·m].
    """
    root = np.sqrt(c0)
    return theta / c0**2, 2.0 * theta / c0, spring / (2.0 * c0 * root), 1.5 * spring / root
