"""Exceptions raised by exo_vsa.

Every error the library raises on purpose derives from :class:`ExoVsaError`. Subclasses carry the
offending field, value and valid range so that callers can both read the message and act on it.
"""

from __future__ import annotations

from typing import Any


class ExoVsaError(Exception):
    """Root of every exception raised on purpose by exo_vsa."""


class ParameterError(ExoVsaError, ValueError):
    """A parameter or argument is outside its valid range.

    Attributes:
        field: Name of the offending field or argument.
        value: The value that was refused.
        valid: Human-readable description of the valid range.
    """

    def __init__(self, field: str, value: Any, valid: str, detail: str = "") -> None:
        self.field = field
        self.value = value
        self.valid = valid
        message = f"{field} = {value!r} is invalid: expected {valid}"
        if detail:
            message += f" ({detail})"
        super().__init__(message)


class FrameNotFound(ParameterError):  # noqa: N818 - pink's name for the same error
    """A frame name is not in the model.

    Attributes:
        frames: The model's frame names (the valid choices, listed in the message).
    """

    def __init__(self, name: str, frames: list[str]) -> None:
        self.frames = list(frames)
        super().__init__("frame", name, f"one of the model's frames {self.frames}")


class CommandError(ParameterError):
    """A command (stiffness, torque, pivot set point) sent to a controller is refused."""


class URDFError(ExoVsaError, ValueError):
    """A URDF (or its actuator sidecar) is refused before any parser builds a model from it.

    Attributes:
        element: The link, joint, transmission or key the problem is about.
        reason: What is wrong with it.
    """

    def __init__(self, element: str, reason: str) -> None:
        self.element = element
        self.reason = reason
        super().__init__(f"{element}: {reason}")


class SimulationError(ExoVsaError, RuntimeError):
    """A simulation diverged or produced a non-finite state.

    Attributes:
        joint: Name of the joint where it was detected (or None).
        time: Simulated time [s] of the tick where it was detected.
    """

    def __init__(self, message: str, joint: str | None = None, time: float | None = None) -> None:
        self.joint = joint
        self.time = time
        super().__init__(message)


class ViewerError(ExoVsaError, RuntimeError):
    """The live viewer's meshcat server could not be started.

    Attributes:
        reason: What went wrong, in words.
    """

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(f"meshcat viewer: {reason}")


class LogError(ExoVsaError, ValueError):
    """A saved log (``log.npz`` / ``metrics.json``) is refused: damaged, hostile or inconsistent.

    Attributes:
        path: The file read.
        key: The array, metadata or zip member the problem is about (``""`` for the file).
        expected: What a valid log holds there.
    """

    def __init__(self, path: Any, key: str, expected: str) -> None:
        self.path = str(path)
        self.key = key
        self.expected = expected
        where = f"{self.path}[{key!r}]" if key else self.path
        super().__init__(f"{where}: expected {expected}")


class OutputError(ExoVsaError, OSError):
    """An output folder cannot be written (checked before a run starts).

    Attributes:
        path: The folder.
        reason: Why it cannot be written.
    """

    def __init__(self, path: Any, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"output folder {self.path}: {reason}")


class PatientTypeError(ExoVsaError, TypeError):
    """Something that is not a :class:`~exo_vsa.patients.PatientModel` was given as the
    patient (most often the body size, an ``Anthropometry``).

    Attributes:
        value: The object refused.
    """

    def __init__(self, value: Any) -> None:
        self.value = value
        kind = type(value).__name__
        hint = ""
        if kind in ("Anthropometry", "Patient"):
            hint = (
                f" ({kind} is the body size: pass it to load_exoskeleton(anthropometry=...); "
                "for the behaviour use task.patient(), e.g. task.patient().with_spasticity())"
            )
        super().__init__(
            f"patient = {value!r} is invalid: expected an exo_vsa.patients.PatientModel{hint}"
        )


class TaskArmError(ExoVsaError, ValueError):
    """A task needs the shoulder/elbow exoskeleton (its joints and the patient's arm) and was
    given another arm.

    Attributes:
        task: The task id.
        joints: The arm's actuated joints.
        reason: Why the task needs the exoskeleton.
    """

    def __init__(self, task: str, joints: tuple[str, ...], reason: str) -> None:
        self.task = task
        self.joints = joints
        self.reason = reason
        super().__init__(
            f"task {task!r} needs the exoskeleton (joints shoulder_abduction, shoulder_flexion, "
            f"shoulder_rotation, elbow_flexion with a patient's arm), got joints {list(joints)}: "
            f"{reason}"
        )


class StudyError(ExoVsaError, ValueError):
    """A study file is refused: an unknown key or a value outside its valid range.

    Attributes:
        path: The study file (or ``"<study>"`` for one built in memory).
        key: Dotted key of the offending entry (``"task.params.move_time"``).
        value: The value refused.
        valid: What is accepted.
    """

    def __init__(self, path: str, key: str, value: Any, valid: str) -> None:
        self.path = path
        self.key = key
        self.value = value
        self.valid = valid
        super().__init__(f"{path}: {key} = {value!r} is invalid: expected {valid}")


class MissingExtraError(ExoVsaError, ImportError):
    """An optional dependency is not installed.

    Attributes:
        package: The missing package (``"pandas"``).
        extra: The ``exo_vsa`` extra that installs it (``"tables"``).
        purpose: What needed it.
    """

    def __init__(self, package: str, extra: str, purpose: str) -> None:
        self.package = package
        self.extra = extra
        self.purpose = purpose
        super().__init__(
            f"{purpose} needs {package}, which is not installed: pip install 'exo_vsa[{extra}]'"
        )
