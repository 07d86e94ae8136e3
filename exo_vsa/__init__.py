"""exo_vsa: a shoulder/elbow exoskeleton driven by DSO-VSA variable stiffness actuators."""

from exo_vsa.actuator import DSOVSA, CascadePI, DSOVSAParams, datasheet
from exo_vsa.allocation import Allocation, ImpedanceAllocator, ImpedanceTarget
from exo_vsa.exceptions import (
    CommandError,
    ExoVsaError,
    LogError,
    MissingExtraError,
    OutputError,
    ParameterError,
    PatientTypeError,
    SimulationError,
    StudyError,
    TaskArmError,
    URDFError,
)
from exo_vsa.patients import PatientModel
from exo_vsa.robot import Anthropometry, ExoModel, Misalignment, Patient, load_exoskeleton
from exo_vsa.sim import SimLog, SimSettings, Simulator, simulate
from exo_vsa.study import Study, load_study, run_study
from exo_vsa.tasks import TASKS, ReferenceTask, Task

__version__ = "0.1.0"

__all__ = [
    "DSOVSA",
    "TASKS",
    "Allocation",
    "Anthropometry",
    "CascadePI",
    "CommandError",
    "DSOVSAParams",
    "ExoModel",
    "ExoVsaError",
    "ImpedanceAllocator",
    "ImpedanceTarget",
    "LogError",
    "OutputError",
    "Misalignment",
    "MissingExtraError",
    "ParameterError",
    "Patient",
    "PatientModel",
    "PatientTypeError",
    "ReferenceTask",
    "SimLog",
    "SimSettings",
    "SimulationError",
    "Simulator",
    "Study",
    "StudyError",
    "Task",
    "TaskArmError",
    "URDFError",
    "__version__",
    "datasheet",
    "load_exoskeleton",
    "load_study",
    "run_study",
    "simulate",
]
