"""Reference runs only: hands the controller the plant's true velocity."""

from __future__ import annotations

from typing import Any

from ..kernels.observers import TRUE_VELOCITY
from ..layout import KF, Rows
from ..model import RobotModel
from ..registry import OBSERVERS
from .observer import Observer


@OBSERVERS.register("true", "the plant's velocity, for reference runs")
class TrueVelocity(Observer):
    """Not an observer: reads the simulated robot's velocity (x̂2 ← q̇ after each plant step).

    Args:
        model: The robot model (its joints; the velocity read is the plant's).
    """

    reads_true_state = True

    def __init__(self, model: RobotModel):
        self.model = model

    @classmethod
    def from_config(cls, scenario: Any) -> TrueVelocity:
        """The pass-through of the scenario's plant velocity."""
        return cls(scenario.nominal_model)

    def write(self, params: Rows, n: int, control_period: float) -> None:
        params.I[KF.OBSERVER, n] = TRUE_VELOCITY
