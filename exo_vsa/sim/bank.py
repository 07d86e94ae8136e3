"""The actuator bank: every joint's DSO-VSA and cascade PI as records, owned in one place.

The bank owns the constants (:data:`~exo_vsa.actuator.records.ACTUATOR`), the controller states
(:data:`~exo_vsa.actuator.records.CONTROLLER_STATE`) and the plant states
(:data:`~exo_vsa.actuator.records.PLANT_STATE`) of n actuators, in the same records the
single-actuator classes :class:`~exo_vsa.actuator.CascadePI` and
:class:`~exo_vsa.actuator.DSOVSA` hold one of: the compiled kernels are the same for both.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from exo_vsa._numba import records
from exo_vsa.actuator import CascadeGains, ControlStatus, DSOVSAParams, DynamicsParams
from exo_vsa.actuator.controller import status_from_flags
from exo_vsa.actuator.records import (
    ACTUATOR,
    CONTROLLER_STATE,
    LAW_DSO,
    PLANT_STATE,
    pack_actuator,
    plant_state_list,
    plant_state_of,
)


class ActuatorBank:
    """n actuators and their controllers (records, SI units).

    Args:
        params: Static parameters, one per joint.
        dynamics: Motors, inertias, friction and contacts (every joint).
        gains: Cascade PI gains (every joint).
        law: Spring law (``records.LAW_*``).

    Attributes:
        actuators: (n,) :data:`ACTUATOR` records (constants).
        controllers: (n,) :data:`CONTROLLER_STATE` records.
        plants: (n,) :data:`PLANT_STATE` records.
        arrays: ``(actuators, controllers, plants)``, the bank as the kernels take it.
    """

    def __init__(
        self,
        params: Sequence[DSOVSAParams],
        dynamics: DynamicsParams,
        gains: CascadeGains,
        law: int = LAW_DSO,
    ) -> None:
        self.n = n = len(params)
        self.params = tuple(params)
        self.actuators = records(ACTUATOR, n)
        for i, p in enumerate(params):
            pack_actuator(p, dynamics, gains, law, out=self.actuators[i])
        self.controllers = records(CONTROLLER_STATE, n)
        self.plants = records(PLANT_STATE, n)
        self.arrays = (self.actuators, self.controllers, self.plants)

    def plant_state(self, i: int) -> list[float]:
        """Joint ``i``'s ``[theta_pos, theta_pivot, rate_pos, rate_pivot]`` [rad, rad/s]."""
        return plant_state_list(self.plants[i])

    def set_plant_state(self, i: int, state: Sequence[float]) -> None:
        """Set joint ``i``'s plant state ``[theta_pos, theta_pivot, rate_pos, rate_pivot]``."""
        plant_state_of(state, self.plants[i])

    def status(self, i: int) -> ControlStatus:
        """Joint ``i``'s controller status after the last tick."""
        return status_from_flags(int(self.controllers[i]["status_flags"]))

    def preload(self, i: int, current_1: float, current_2: float) -> None:
        """Start joint ``i``'s inner velocity integrators at these currents [A]."""
        self.controllers[i]["int_v_1"] = float(current_1)
        self.controllers[i]["int_v_2"] = float(current_2)

    def field(self, name: str) -> Any:
        """A constant of every actuator, e.g. ``bank.field("nominal_torque")`` (n,)."""
        return self.actuators[name].copy()


__all__ = ["ActuatorBank"]
