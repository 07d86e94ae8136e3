"""A patient made of several models whose torques add (e.g. relaxed arm + voluntary + spasm)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from exo_vsa.exceptions import ParameterError
from exo_vsa.patients.model import PatientModel


class CompositePatient(PatientModel):
    """Sum of the torques of ``models``.

    Args:
        models: One or more patient models.

    Raises:
        ParameterError: ``models`` is empty or holds something that is not a PatientModel.
    """

    def __init__(self, models: Sequence[PatientModel]) -> None:
        models = tuple(models)
        if not models or not all(isinstance(m, PatientModel) for m in models):
            raise ParameterError("models", models, "a non-empty sequence of PatientModel")
        self.models = models
        self.name = "+".join(m.name for m in models)
        self._out = np.zeros(0)

    def reset(self, exo: Any) -> None:
        for model in self.models:
            model.reset(exo)
        self._out = np.zeros(len(exo.joint_names))

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        out = self._out
        out[:] = 0.0
        for model in self.models:
            out += model.torque(t, q, v)
        return out
