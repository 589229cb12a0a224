"""The joint position sensor: the only output of the plant the controller sees.

Besides the ideal encoder it can inject the two measurement faults a
controller should ride through (issue 6): a *stuck* sensor that keeps
returning the value it had when it froze, and a one-sample *spike* (an
outlier) added to the reading.
"""

from __future__ import annotations

import numpy as np

from .model import RobotModel


class PositionSensor:
    """Joint encoder with optional stuck-value and outlier faults.

    Args:
        model: Robot model (spikes are added on the configuration manifold).
        stuck_start: Time the reading freezes [s]; None for never.
        stuck_duration: How long it stays frozen [s].
        spike_time: Time of a one-sample outlier [s]; None for none.
        spike: The outlier added to each joint coordinate at ``spike_time`` [rad or m].
    """

    def __init__(self, model: RobotModel, stuck_start: float | None = None, stuck_duration: float = 0.0,
                 spike_time: float | None = None, spike: np.ndarray | None = None):
        self.model = model
        self.stuck_start = stuck_start
        self.stuck_duration = stuck_duration
        self.spike_time = spike_time
        self.spike = np.zeros(model.nv) if spike is None else np.asarray(spike, dtype=float)
        self.reset()

    def reset(self) -> None:
        """Forget the frozen value and whether the spike has fired."""
        self._frozen: np.ndarray | None = None
        self._spike_done = False
        self.faulty_samples = 0  # samples that were stuck or spiked

    def sample(self, t: float, position: np.ndarray) -> np.ndarray:
        """Measured configuration at time ``t`` [s] for the true configuration ``position``."""
        if self.stuck_start is not None and self.stuck_start <= t < self.stuck_start + self.stuck_duration:
            if self._frozen is None:
                self._frozen = position.copy()
            self.faulty_samples += 1
            return self._frozen.copy()
        self._frozen = None
        if self.spike_time is not None and not self._spike_done and t >= self.spike_time:
            self._spike_done = True
            self.faulty_samples += 1
            return self.model.integrate(position, self.spike)
        return position.copy()
