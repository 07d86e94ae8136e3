"""Behavioural patient models: the joint torques a patient's arm produces."""

from exo_vsa.patients.model import NoPatient, PatientModel

__all__ = ["NoPatient", "PatientModel"]
