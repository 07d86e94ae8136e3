"""Rehabilitation tasks (therapy modes) and their command-line ids."""

from exo_vsa.tasks.task import Task

#: Command-line id -> task class.
TASKS: dict[str, type[Task]] = {}

__all__ = ["TASKS", "Task"]
