"""Impedance allocation: task-space impedance goals -> per-joint stiffness and torque (OSQP)."""

from exo_vsa.allocation.allocator import (
    Allocation,
    AllocatorSettings,
    ImpedanceAllocator,
)
from exo_vsa.allocation.congruence import loaded_cartesian_stiffness
from exo_vsa.allocation.osqp_solver import OSQPSolver, Solution
from exo_vsa.allocation.problem import AllocationProblem
from exo_vsa.allocation.target import ImpedanceTarget
from exo_vsa.exceptions import FrameNotFound

__all__ = [
    "Allocation",
    "AllocationProblem",
    "AllocatorSettings",
    "FrameNotFound",
    "ImpedanceAllocator",
    "ImpedanceTarget",
    "OSQPSolver",
    "Solution",
    "loaded_cartesian_stiffness",
]
