"""exo_vsa: a shoulder/elbow exoskeleton driven by DSO-VSA variable stiffness actuators."""

from exo_vsa.actuator import DSOVSA, CascadePI, DSOVSAParams, datasheet
from exo_vsa.allocation import Allocation, ImpedanceAllocator, ImpedanceTarget
from exo_vsa.exceptions import (
    CommandError,
    ExoVsaError,
    LogError,
    OutputError,
    ParameterError,
    SimulationError,
    URDFError,
)
from exo_vsa.patients import PatientModel
from exo_vsa.robot import ExoModel, Patient, load_exoskeleton
from exo_vsa.sim import SimLog, SimSettings, Simulator, simulate
from exo_vsa.tasks import TASKS, Task

__version__ = "0.1.0"

__all__ = [
    "DSOVSA",
    "TASKS",
    "Allocation",
    "CascadePI",
    "CommandError",
    "DSOVSAParams",
    "ExoModel",
    "ExoVsaError",
    "ImpedanceAllocator",
    "ImpedanceTarget",
    "LogError",
    "OutputError",
    "ParameterError",
    "Patient",
    "PatientModel",
    "SimLog",
    "SimSettings",
    "SimulationError",
    "Simulator",
    "Task",
    "URDFError",
    "__version__",
    "datasheet",
    "load_exoskeleton",
    "simulate",
]
