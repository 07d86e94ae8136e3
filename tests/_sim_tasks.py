"""Small tasks the simulator tests share."""

import numpy as np

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.tasks import Task


class Free(Task):
    """No stiffness, no torque: with the actuators removed the chains swing freely from
    ``q0`` [rad]."""

    name = "free"

    def __init__(self, q0):
        self.q0 = np.asarray(q0, float)

    def setup(self, exo, duration, dt):
        super().setup(exo, duration, dt)
        return self.q0.copy()

    def target(self, t, q, v):
        return ImpedanceTarget()

    def command(self, t, q, v):
        return q.copy(), np.zeros(len(self.q0))
