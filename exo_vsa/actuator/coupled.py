"""A coupled baseline: a variable-lever VSA whose stiffness depends on the deflection.

Template: AwAS-II's law ``tau = 2 K n^2 sin(phi) cos(phi)``, stiffness
``2 K n^2 (2 cos^2 phi - 1)`` (Jafari et al., AwAS-II, ICRA 2011), with ``phi`` the
deflection. Parameterised to match the DSO-VSA at zero deflection: ``2 K n(l_s)^2 = k(l_s)``
(the DSO-VSA's stiffness at the same pivot), so ``tau = k(l_s) sin(2 phi) / 2`` and the
stiffness is ``k(l_s) cos(2 phi)``. It keeps the same motors and DTM, so only the spring law
differs; and as in a lever design whose spring energy ``E = k(l_s) sin^2(phi) / 2`` depends on
the pivot, the load back-drives the pivot with ``-dE/dtheta_pivot``.

Holding a constant stiffness therefore needs the pivot to follow the deflection
(``k(l_s) = delta_d / cos(2 phi)``): :class:`CoupledCascadePI` does so with the same cascade
structure, and the pivot motion and the torque ripple it causes are what the decoupling
experiment compares. Sign convention as :mod:`exo_vsa.actuator.dynamics` (torque on the link).
"""

from __future__ import annotations

import math

from exo_vsa.actuator.controller import CascadePI
from exo_vsa.actuator.dynamics import DSOVSA
from exo_vsa.actuator.records import LAW_COUPLED


class CoupledVSA(DSOVSA):
    """The coupled baseline plant (same state layout and API as :class:`DSOVSA`); its spring
    is the kernels' ``LAW_COUPLED`` (:func:`exo_vsa.actuator.kernels.spring`)."""

    law = LAW_COUPLED

    def local_stiffness(self, state: list[float], q_out: float) -> float:
        """Stiffness ``k(l_s) cos(2 phi)`` felt at the current deflection [N·m/rad]."""
        return self.stiffness(state) * math.cos(2.0 * (q_out - state[0]))


class CoupledCascadePI(CascadePI):
    """The same cascade PI, with the set points of the coupled law (``LAW_COUPLED``).

    The pivot set point makes the local stiffness ``k(l_s) cos(2 phi_meas)`` equal the
    desired one; the deflection set point inverts ``torque = -k sin(2 phi) / 2``.
    """

    law = LAW_COUPLED
