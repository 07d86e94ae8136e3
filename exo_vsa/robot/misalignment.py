"""Misalignment: where the exoskeleton's joint centres sit relative to the patient's own.

No exoskeleton's joint axes coincide with the anatomical ones: the glenohumeral centre moves
with the shoulder girdle, the elbow axis is found by palpation to a centimetre or so
(Schiele & van der Helm, IEEE TNSRE 14, 2006, discuss the offsets and the forces they cause).
This record is the offset, a parameter of the fit (``exo-vsa fit --misalignment``,
``Anthropometry(misalignment=...)``), default zero. It moves the exoskeleton's joints only in
the physical model (:mod:`exo_vsa.robot.coupling`); the controller's model (``ExoModel.model``)
stays the nominal fit, as a real controller does not know the offset.

Frames: each offset is expressed in the frame of the exoskeleton link that carries the joint
(the base for the shoulder, ``upper_arm_link`` for the elbow; x forward, y left, z up along the
segment at q = 0, right arm; mirrored with the arm for the left side). The elbow offset is
relative to the elbow's nominal place on the (possibly offset) exoskeleton upper arm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from exo_vsa.exceptions import ParameterError

#: Largest offset accepted [m] (beyond it the cuffs' small-rotation model is meaningless).
MAX_OFFSET = 0.1
#: Largest axis tilt accepted, per rpy component [rad] (10 deg).
MAX_TILT = math.radians(10.0)


def _vector(name: str, value: object, bound: float, unit: str) -> tuple[float, float, float]:
    try:
        parts = tuple(float(v) for v in value)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise ParameterError(name, value, f"three numbers [{unit}]") from None
    if len(parts) != 3 or not all(math.isfinite(p) and abs(p) <= bound for p in parts):
        raise ParameterError(name, value, f"three finite numbers within +-{bound} {unit}")
    return parts  # type: ignore[return-value]


@dataclass(frozen=True)
class Misalignment:
    """Offset of the exoskeleton's joint centres (and axes) from the anatomical ones.

    Attributes:
        shoulder: Offset of the exoskeleton's shoulder centre (all three axes) [m], (3,), in
            the base frame.
        elbow: Offset of the exoskeleton's elbow axis [m], (3,), in the upper arm link's frame
            (e.g. ``(0, 0, -0.02)``: 2 cm distal along the humerus; ``(0.02, 0, 0)``: 2 cm
            anterior).
        shoulder_tilt: Tilt of the exoskeleton's shoulder joint frame [rad], rpy (3,).
        elbow_tilt: Tilt of the exoskeleton's elbow axis [rad], rpy (3,).
    """

    shoulder: tuple[float, float, float] = (0.0, 0.0, 0.0)
    elbow: tuple[float, float, float] = (0.0, 0.0, 0.0)
    shoulder_tilt: tuple[float, float, float] = (0.0, 0.0, 0.0)
    elbow_tilt: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("shoulder", "elbow"):
            value = _vector(name, getattr(self, name), MAX_OFFSET, "m")
            object.__setattr__(self, name, value)
        for name in ("shoulder_tilt", "elbow_tilt"):
            value = _vector(name, getattr(self, name), MAX_TILT, "rad")
            object.__setattr__(self, name, value)

    @property
    def is_zero(self) -> bool:
        """No offset and no tilt."""
        return not any(any(getattr(self, n)) for n in self.__dataclass_fields__)

    @classmethod
    def parse(cls, text: str) -> Misalignment:
        """From ``"elbow=0,0,-0.02;shoulder=0.01,0,0"`` (the command line's form; metres and
        radians; any subset of the fields).

        Raises:
            ParameterError: An unknown field or a malformed vector.
        """
        values: dict[str, tuple[float, ...]] = {}
        for item in filter(None, (part.strip() for part in text.split(";"))):
            name, _, vector = item.partition("=")
            name = name.strip()
            if name not in cls.__dataclass_fields__:
                raise ParameterError(
                    "misalignment", item, f"one of {sorted(cls.__dataclass_fields__)}=x,y,z"
                )
            try:
                values[name] = tuple(float(v) for v in vector.split(","))
            except ValueError:
                raise ParameterError(name, vector, "three comma-separated numbers") from None
        return cls(**values)  # type: ignore[arg-type]


__all__ = ["MAX_OFFSET", "MAX_TILT", "Misalignment"]
