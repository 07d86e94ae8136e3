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
