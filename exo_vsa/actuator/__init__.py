"""DSO-VSA actuator physics: parameters, stiffness mechanism, differential transmission."""

from exo_vsa.actuator import dtm, vsm
from exo_vsa.actuator.datasheet import datasheet
from exo_vsa.actuator.params import DSOVSAParams

__all__ = ["DSOVSAParams", "datasheet", "dtm", "vsm"]
