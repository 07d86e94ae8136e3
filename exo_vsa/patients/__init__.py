"""Behavioural patient models: the joint torques a patient's arm produces."""

from exo_vsa.patients.composite import CompositePatient
from exo_vsa.patients.model import NoPatient, PatientModel, check_patient_model
from exo_vsa.patients.passive import PassiveArmParams, RelaxedArm
from exo_vsa.patients.spasm import SpasmEvent, SpasmParams, spasm_profile
from exo_vsa.patients.spasticity import Spasticity, SpasticityParams
from exo_vsa.patients.voluntary import Intent, VoluntaryEffort, VoluntaryParams


def default(
    impairment: float = 0.5,
    spasticity: SpasticityParams | bool | None = None,
    intent: Intent | None = None,
) -> PatientModel:
    """The default patient in one call: the relaxed arm plus a voluntary effort of the given
    impairment (following ``intent``, e.g. a task's ``intent``; None: holding the posture),
    plus a stretch reflex when ``spasticity`` is True (its defaults) or a
    :class:`SpasticityParams`.

    Args:
        impairment: 0 (none) .. 1 (paralysed) [-].
        spasticity: None/False: none; True: :class:`Spasticity` defaults; or its parameters.
        intent: What the voluntary effort tracks, ``intent(t) -> (q [rad], v [rad/s])``.
    """
    patient = CompositePatient([RelaxedArm(), VoluntaryEffort(impairment, intent)])
    if spasticity is True:
        return patient.with_spasticity()
    if isinstance(spasticity, SpasticityParams):
        return patient.with_spasticity(spasticity)
    return patient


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
    "check_patient_model",
    "default",
    "spasm_profile",
]
