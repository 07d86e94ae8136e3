"""Encoders of one DSO-VSA: quantisation of the motor-side and output angles (pure functions).

The paper reads two motor-side encoders at 0.088 deg/pulse (on M1's driving gear and on M2's
driving shaft) and an output encoder. Here both motor encoders count the rotor angles
``phi_1, phi_2`` [rad] and the output encoder counts the link angle; each resolution is
configurable (default: ``DSOVSAParams.encoder_resolution``). Counting is incremental (floor), so
the measurement error is in ``[-resolution, 0]``.
"""

from __future__ import annotations

import math

from exo_vsa.exceptions import ParameterError


def quantise(angle: float, resolution: float) -> float:
    """Angle [rad] as an incremental encoder of ``resolution`` [rad/pulse] reports it.

    ``resolution = 0`` means an ideal sensor (the angle itself).

    Raises:
        ParameterError: If ``resolution`` is negative or not finite.
    """
    if not (resolution >= 0.0 and math.isfinite(resolution)):
        raise ParameterError("resolution", resolution, "a finite value >= 0 rad/pulse")
    if resolution == 0.0:
        return angle
    return resolution * math.floor(angle / resolution)


def _quantise_unchecked(angle: float, resolution: float) -> float:
    """:func:`quantise` without the check (per-tick use with a validated resolution)."""
    if resolution == 0.0:
        return angle
    return resolution * math.floor(angle / resolution)
