r"""The QP's linearisation of the DSO-VSA torque envelope: tangent rows at the last command.

The envelope itself is :func:`exo_vsa.actuator.laws.torque_envelope` (reference section 8),
written in compliance ``c = 1/stiffness`` [rad/(N·m)]:

.. math:: \tau_{env}(c) = \min(\tau_{stop}(c),\; \tau_{spring}(c),\; \tau_{nom}),\quad
    \tau_{stop} = \theta_{mech}/c,\; \tau_{spring} = h_{s,max}\sqrt{k_s/c}

Three pieces, each convex and decreasing in c, joined by concave kinks, so the envelope itself is
not convex. The minimum of the tangents of *every* piece at a linearisation point ``c0`` lies
below the envelope everywhere (each tangent lies below its own convex piece): that gives linear
rows that are a conservative inner approximation, exact at ``c0``. In the QP's relative
variables ``x = c / c0``, ``y = tau / tau_nom`` the tangents read

.. math:: |y| \le s_{stop} (2 - x), \qquad |y| \le s_{spring} (3 - x) / 2

with :math:`s = \mathrm{shrink}\,\tau_{piece}(c_0)/\tau_{nom}` (``shrink`` is the fraction of the
envelope a command may use, see ``AllocatorSettings``).

A consequence (a rate limit in disguise): the tangent of :math:`\theta_{mech}/c` reaches zero at
``c = 2 c0``, so with these rows the compliance can at most double per solve.
"""

from __future__ import annotations

from exo_vsa._numba import njit
from exo_vsa.actuator import laws


@njit(cache=True)
def tangent_slopes(a, compliance: float, shrink: float) -> tuple[float, float]:  # noqa: ANN001
    """``(s_stop, s_spring)`` [-] of the tangent rows at ``compliance`` c0 [rad/(N·m)] for the
    :data:`~exo_vsa.actuator.records.ACTUATOR` record ``a`` (module docstring)."""
    stiffness = 1.0 / compliance
    scale = shrink / a.nominal_torque
    return scale * laws.stop_torque(a, stiffness), scale * laws.spring_torque(a, stiffness)


__all__ = ["tangent_slopes"]
