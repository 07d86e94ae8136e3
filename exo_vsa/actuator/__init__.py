"""DSO-VSA actuator physics: parameters, stiffness mechanism, differential transmission,
motors, dynamics, sensors, the cascade PI and the coupled baseline (the paper's HVSA)."""

from exo_vsa.actuator import dtm, sensors, vsm
from exo_vsa.actuator.controller import TRACKING_GAINS, CascadeGains, CascadePI, ControlStatus
from exo_vsa.actuator.coupled import CoupledCascadePI, CoupledVSA, HVSAParams
from exo_vsa.actuator.datasheet import datasheet
from exo_vsa.actuator.dynamics import DSOVSA, DynamicsParams, series_stiffness
from exo_vsa.actuator.motor import MotorParams, m1_dt50, m2_ec60
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.actuator.sensors import quantise

__all__ = [
    "DSOVSA",
    "CascadeGains",
    "CascadePI",
    "ControlStatus",
    "CoupledCascadePI",
    "CoupledVSA",
    "DSOVSAParams",
    "DynamicsParams",
    "HVSAParams",
    "MotorParams",
    "TRACKING_GAINS",
    "datasheet",
    "dtm",
    "m1_dt50",
    "m2_ec60",
    "quantise",
    "sensors",
    "series_stiffness",
    "vsm",
]
