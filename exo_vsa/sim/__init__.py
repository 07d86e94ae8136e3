"""Closed-loop multi-joint simulation: exo + arm, DSO-VSAs, allocator, cascade PIs."""

from exo_vsa.sim.log import SimLog
from exo_vsa.sim.simulator import SimSettings, Simulator, simulate

__all__ = ["SimLog", "SimSettings", "Simulator", "simulate"]
