"""Typed safety events: an injected fault starting or ending, a supervisor detection, a
reaction. They are data (frozen, JSON-ready) and end up in ``metrics["events"]`` of the run."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class SafetyEvent:
    """One logged safety event.

    Attributes:
        kind: What happened: ``"fault_start"`` / ``"fault_end"`` (an injected fault, its kind in
            ``details["fault"]``), ``"detected"`` (a supervisor check tripped, the check in
            ``details["check"]``, the reaction in ``details["reaction"]``).
        joint: The joint it concerns, or None for the whole arm (a cuff, the allocator).
        time: Simulated time [s].
        details: Kind-specific values (SI; JSON types).
    """

    kind: str
    joint: str | None
    time: float
    details: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (non-finite numbers as None)."""
        details = {
            key: (None if isinstance(value, float) and not math.isfinite(value) else value)
            for key, value in self.details.items()
        }
        return {"kind": self.kind, "joint": self.joint, "time": self.time, "details": details}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SafetyEvent:
        """The inverse of :meth:`as_dict` (a log loaded from ``metrics.json``)."""
        return cls(data["kind"], data.get("joint"), float(data["time"]), dict(data["details"]))


__all__ = ["SafetyEvent"]
