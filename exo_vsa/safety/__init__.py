"""Safety: fault injection as data, the safety supervisor, cuff forces on the patient and the
fault campaign (:mod:`exo_vsa.safety.campaign`, imported on demand: it runs simulations)."""

from exo_vsa.safety.cuffs import CUFF_LIMITS, BodyRegionLimit, cuff_forces
from exo_vsa.safety.events import SafetyEvent
from exo_vsa.safety.faults import FAULT_KINDS, Fault, FaultSchedule
from exo_vsa.safety.supervisor import Supervisor, SupervisorSettings

__all__ = [
    "CUFF_LIMITS",
    "FAULT_KINDS",
    "BodyRegionLimit",
    "Fault",
    "FaultSchedule",
    "SafetyEvent",
    "Supervisor",
    "SupervisorSettings",
    "cuff_forces",
]
