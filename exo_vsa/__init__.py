"""exo_vsa: a shoulder/elbow exoskeleton driven by DSO-VSA variable stiffness actuators."""

from exo_vsa.actuator import DSOVSA, CascadePI, DSOVSAParams, datasheet
from exo_vsa.exceptions import (
    CommandError,
    ExoVsaError,
    ParameterError,
    SimulationError,
    URDFError,
)

__version__ = "0.1.0"

__all__ = [
    "DSOVSA",
    "CascadePI",
    "CommandError",
    "DSOVSAParams",
    "ExoVsaError",
    "ParameterError",
    "SimulationError",
    "URDFError",
    "__version__",
    "datasheet",
]
