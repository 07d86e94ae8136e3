"""Shared data of the viz tests: the 4-joint primitive-visual arm and a short synthetic log."""

from __future__ import annotations

import functools
from pathlib import Path

from exo_vsa.viz.demo_log import synthetic_log

ARM_URDF = Path(__file__).parent / "data" / "arm4.urdf"


@functools.cache
def short_log() -> dict:
    """A 1.5 s, 1 kHz synthetic SimLog of the test arm, with inf/NaN stiffness rows."""
    return synthetic_log(ARM_URDF, "hand", duration_s=1.5, rate_hz=1000.0, singular_every=50)
