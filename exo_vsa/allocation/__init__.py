"""Impedance allocation: task-space impedance goals -> per-joint stiffness and torque (OSQP)."""

from exo_vsa.allocation.allocator import (
    Allocation,
    AllocatorSettings,
    FrameNotFound,
    ImpedanceAllocator,
    loaded_cartesian_stiffness,
)
from exo_vsa.allocation.problem import AllocationProblem, build_problem
from exo_vsa.allocation.target import ImpedanceTarget

__all__ = [
    "Allocation",
    "AllocationProblem",
    "AllocatorSettings",
    "FrameNotFound",
    "ImpedanceAllocator",
    "ImpedanceTarget",
    "build_problem",
    "loaded_cartesian_stiffness",
]
