"""Rehabilitation tasks (therapy modes) and their command-line ids."""

from exo_vsa.tasks.assist_reaching import (
    AssistAsNeeded,
    AssistAsNeededParams,
    AssistReachingTask,
    ReachingParams,
)
from exo_vsa.tasks.haptic_tunnel import HapticTunnelTask, TunnelParams, tunnel_stiffness
from exo_vsa.tasks.ik import IKError, hand_path_ik, solve_hand_ik
from exo_vsa.tasks.passive_rom import PassiveROMParams, PassiveROMTask
from exo_vsa.tasks.reference_task import ReferenceTask, TargetCache
from exo_vsa.tasks.resistive import ResistiveParams, ResistiveTask
from exo_vsa.tasks.task import Task
from exo_vsa.tasks.trajectory import SampledReference, minimum_jerk, waypoint_reference
from exo_vsa.tasks.transparent import TransparentParams, TransparentTask

#: Command-line id -> task class (each constructible with no arguments; those with a default
#: patient take ``impairment=`` too).
TASKS: dict[str, type[Task]] = {
    task.name: task
    for task in (
        PassiveROMTask,
        AssistReachingTask,
        HapticTunnelTask,
        ResistiveTask,
        TransparentTask,
    )
}

__all__ = [
    "TASKS",
    "AssistAsNeeded",
    "AssistAsNeededParams",
    "AssistReachingTask",
    "HapticTunnelTask",
    "IKError",
    "PassiveROMParams",
    "PassiveROMTask",
    "ReachingParams",
    "ReferenceTask",
    "ResistiveParams",
    "ResistiveTask",
    "SampledReference",
    "TargetCache",
    "Task",
    "TransparentParams",
    "TransparentTask",
    "TunnelParams",
    "hand_path_ik",
    "minimum_jerk",
    "solve_hand_ik",
    "tunnel_stiffness",
    "waypoint_reference",
]
