"""The paper's experiments re-run in simulation (reference section 6), one function each."""

from exo_vsa.experiments.paper import (
    calibration,
    decoupling,
    load_sharing,
    nominal,
    stiffness_regulation,
    torque_control,
)

__all__ = [
    "calibration",
    "decoupling",
    "load_sharing",
    "nominal",
    "stiffness_regulation",
    "torque_control",
]
