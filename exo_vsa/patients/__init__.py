"""Behavioural patient models: the joint torques a patient's arm produces."""

from exo_vsa.patients.composite import CompositePatient
from exo_vsa.patients.model import NoPatient, PatientModel
from exo_vsa.patients.passive import PassiveArmParams, RelaxedArm
from exo_vsa.patients.spasm import SpasmEvent, SpasmParams, spasm_profile
from exo_vsa.patients.spasticity import Spasticity, SpasticityParams
from exo_vsa.patients.voluntary import Intent, VoluntaryEffort, VoluntaryParams

__all__ = [
    "CompositePatient",
    "Intent",
    "NoPatient",
    "PassiveArmParams",
    "PatientModel",
    "RelaxedArm",
    "SpasmEvent",
    "SpasmParams",
    "Spasticity",
    "SpasticityParams",
    "VoluntaryEffort",
    "VoluntaryParams",
    "spasm_profile",
]
