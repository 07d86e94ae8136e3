"""exo_vsa: a shoulder/elbow exoskeleton driven by DSO-VSA variable stiffness actuators."""

from exo_vsa.actuator import DSOVSA, CascadePI, DSOVSAParams, datasheet
from exo_vsa.exceptions import (
    CommandError,
    ExoVsaError,
    ParameterError,
    SimulationError,
    URDFError,
)
from exo_vsa.robot import ExoModel, Patient, load_exoskeleton

__version__ = "0.1.0"

__all__ = [
    "DSOVSA",
    "CascadePI",
    "CommandError",
    "DSOVSAParams",
    "ExoModel",
    "ExoVsaError",
    "ParameterError",
    "Patient",
    "SimulationError",
    "URDFError",
    "__version__",
    "datasheet",
    "load_exoskeleton",
]
