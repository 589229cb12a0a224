"""The joint position sensor: the only output of the plant the controller sees.

A measurement of joint coordinate θ (angle [rad] or displacement [m]):

1. *quantised* to the encoder's resolution Δ: θ_q = Δ · round(θ / Δ)
   (Δ = 2π / counts per revolution for revolute joints, a length for
   prismatic ones);
2. plus *noise*, Gaussian with a given standard deviation, from a seeded
   generator;
3. *delayed* by a whole number of samples (the first sample is repeated
   until the pipe fills).

It can also inject the two faults a controller should ride through: a
*stuck* reading that keeps the value it had when it froze, and a
one-sample *spike* (an outlier). Without any of these it is the ideal
encoder and returns the configuration unchanged.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from .model import RobotModel


class PositionSensor:
    """Joint encoder with quantisation, noise, delay and faults.

    Args:
        model: Robot model (readings are formed in joint coordinates).
        stuck_start: Time the reading freezes [s]; None for never.
        stuck_duration: How long it stays frozen [s].
        spike_time: Time of a one-sample outlier [s]; None for none.
        spike: The outlier added to each joint coordinate at ``spike_time`` [rad or m].
        resolution: Quantisation step Δ per joint [rad or m]; 0 for none.
        noise: Standard deviation of the additive noise per joint [rad or m].
        delay: Transport delay in whole samples (≥ 0).
        seed: Seed of the noise generator.
    """

    def __init__(self, model: RobotModel, stuck_start: float | None = None, stuck_duration: float = 0.0,
                 spike_time: float | None = None, spike: np.ndarray | None = None,
                 resolution: np.ndarray | None = None, noise: np.ndarray | None = None,
                 delay: int = 0, seed: int = 0):
        self.model = model
        self.stuck_start = stuck_start
        self.stuck_duration = stuck_duration
        self.spike_time = spike_time
        zeros = np.zeros(model.nv)
        self.spike = zeros if spike is None else np.asarray(spike, dtype=float)
        self.resolution = zeros if resolution is None else np.asarray(resolution, dtype=float)
        self.noise = zeros if noise is None else np.asarray(noise, dtype=float)
        self.delay = int(delay)
        self.seed = seed
        self._shapes_reading = bool(np.any(self.resolution > 0) or np.any(self.noise > 0))
        self.reset()

    @property
    def shapes_reading(self) -> bool:
        """Whether a reading is quantised or noisy (else it is the configuration itself)."""
        return self._shapes_reading

    def noise_draws(self, count: int) -> np.ndarray:
        """The standard-normal draws of the next ``count`` readings, (count, nv): the values ``read``
        would draw one reading at a time (NumPy's generator gives the same stream in one call or many)."""
        return self._rng.standard_normal((count, self.model.nv))

    @property
    def is_ideal(self) -> bool:
        """Whether every sample is the configuration itself (no quantisation, noise, delay or fault)."""
        return not self._shapes_reading and self.delay == 0 and self.stuck_start is None and self.spike_time is None

    def reset(self) -> None:
        """Forget the frozen value, the spike, the delay line; restart the noise."""
        self._frozen: np.ndarray | None = None
        self._spike_done = False
        self._pipe: deque[np.ndarray] = deque(maxlen=self.delay + 1)
        self._rng = np.random.default_rng(self.seed)
        self.faulty_samples = 0  # samples that were stuck or spiked

    def read(self, position: np.ndarray) -> np.ndarray:
        """Quantised and noisy reading of a configuration (no delay, no faults)."""
        if not self._shapes_reading:
            return position.copy()
        model = self.model
        theta = model.difference(model.neutral(), position)
        step = self.resolution
        theta = np.where(step > 0, np.round(theta / np.where(step > 0, step, 1.0)) * step, theta)
        if np.any(self.noise > 0):
            theta = theta + self.noise * self._rng.standard_normal(model.nv)
        return model.configuration(theta)

    def sample(self, t: float, position: np.ndarray) -> np.ndarray:
        """Measured configuration at time ``t`` [s] for the true configuration ``position``."""
        reading = self.read(position)
        self._pipe.append(reading)
        reading = self._pipe[0]  # `delay` samples old once the pipe is full, the first sample before
        if self.stuck_start is not None and self.stuck_start <= t < self.stuck_start + self.stuck_duration:
            if self._frozen is None:
                self._frozen = reading.copy()
            self.faulty_samples += 1
            return self._frozen.copy()
        self._frozen = None
        if self.spike_time is not None and not self._spike_done and t >= self.spike_time:
            self._spike_done = True
            self.faulty_samples += 1
            return self.model.integrate(reading, self.spike)
        return reading.copy()
