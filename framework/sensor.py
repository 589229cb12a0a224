"""The joint position sensor: the only output of the plant the controller sees."""

from __future__ import annotations

import numpy as np


class PositionSensor:
    """An ideal joint encoder: returns the configuration as it is."""

    def reset(self) -> None:
        """Forget any internal state (none for the ideal sensor)."""

    def sample(self, position: np.ndarray) -> np.ndarray:
        """Measured configuration for the true configuration ``position``."""
        return position.copy()
