"""Reference runs only: hands the controller the plant's true velocity."""

from __future__ import annotations

import numpy as np

from ..plant import Plant
from .observer import Estimate, Observer


class TrueVelocity(Observer):
    """Not an observer: reads the simulated robot's velocity, for reference runs.

    Args:
        plant: The simulated robot whose velocity is passed through.
    """

    def __init__(self, plant: Plant):
        self.plant = plant
        self._zero = np.zeros(plant.model.nv)

    def reset(self, position: np.ndarray, velocity: np.ndarray) -> Estimate:
        return Estimate(np.array(position, dtype=float), self.plant.velocity.copy(), self._zero)

    def update(self, measured_position: np.ndarray, torque: np.ndarray, dt: float) -> Estimate:
        return Estimate(np.array(measured_position, dtype=float), self.plant.velocity.copy(), self._zero)
