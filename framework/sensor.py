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
encoder and returns the configuration unchanged. Kernel:
framework/kernels/sensor.py.
"""

from __future__ import annotations

import numpy as np

from .exceptions import ConfigError
from .layout import GF, SF, State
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
        if self.delay < 0 or self.delay != delay:
            raise ConfigError(f"the sensor delay must be a whole number of samples ≥ 0, got {delay}")
        if np.any(self.resolution < 0) or np.any(self.noise < 0):
            raise ConfigError("the sensor's resolution and noise must be ≥ 0")
        self.seed = seed
        self._shapes_reading = bool(np.any(self.resolution > 0) or np.any(self.noise > 0))
        self.reset()

    @property
    def accuracy(self) -> np.ndarray:
        """Per joint, how far a reading can be from the position but for the noise's tails, with a margin of
        two: 2 (half a count + 3σ) = resolution + 6σ [rad or m]. What a sliding-mode observer's output error
        is left with when it slides (framework/observers/sliding_mode.py: the gain adaptation)."""
        return self.resolution + 6.0 * self.noise

    @property
    def shapes_reading(self) -> bool:
        """Whether a reading is quantised or noisy (else it is the configuration itself)."""
        return self._shapes_reading

    def noise_draws(self, count: int) -> np.ndarray:
        """The standard-normal draws of the next ``count`` readings, (count, nv), from the seeded stream
        (NumPy's generator gives the same stream in one call or many)."""
        return self._rng.standard_normal((count, self.model.nv))

    @property
    def is_ideal(self) -> bool:
        """Whether every sample is the configuration itself (no quantisation, noise, delay or fault)."""
        return not self._shapes_reading and self.delay == 0 and self.stuck_start is None and self.spike_time is None

    @property
    def has_noise(self) -> bool:
        """Whether any joint's reading is noisy."""
        return bool(np.any(self.noise > 0))

    def reset(self) -> None:
        """Restart the noise stream (a run's sensor state, the delay line and the faults, is the kernel's)."""
        self._rng = np.random.default_rng(self.seed)
        self.faulty_samples = 0  # samples that were stuck or spiked in the last run

    def write(self, state: State, n: int) -> None:
        """The sensor's settings into scenario row n of the packed state."""
        T, P, I = state.T, state.P, state.I
        T[SF.RESOLUTION, n], T[SF.NOISE, n], T[SF.SPIKE, n] = self.resolution, self.noise, self.spike
        I[GF.SHAPED, n], I[GF.HAS_NOISE, n], I[GF.DELAY, n] = self.shapes_reading, self.has_noise, self.delay
        if self.stuck_start is not None:
            I[GF.HAS_STUCK, n], P[SF.STUCK_START, n] = 1, self.stuck_start
            P[SF.STUCK_END, n] = self.stuck_start + self.stuck_duration
        if self.spike_time is not None:
            I[GF.HAS_SPIKE, n], P[SF.SPIKE_TIME, n] = 1, self.spike_time
