"""Reference runs only: hands the controller the plant's true velocity."""

from __future__ import annotations

from ..layout import GF, TRUE_VELOCITY, State
from ..plant import Plant
from .observer import Observer


class TrueVelocity(Observer):
    """Not an observer: reads the simulated robot's velocity (x̂2 ← q̇ after each plant step).

    Args:
        plant: The simulated robot whose velocity is passed through.
    """

    def __init__(self, plant: Plant):
        self.plant = plant
        self.model = plant.model

    def write(self, state: State, n: int, control_period: float) -> None:
        state.I[GF.OBSERVER, n] = TRUE_VELOCITY
