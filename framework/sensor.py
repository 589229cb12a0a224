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

from collections.abc import Sequence
from typing import Any

import numpy as np

from .exceptions import ConfigError
from .joints import write_joints
from .kernels import sensor as sensor_kernels
from .layout import GF, KF, PF, SF, Rows, State
from .model import RobotModel

#: Noise is drawn this many samples at a time (a long run need not hold all of it).
NOISE_BLOCK = 4096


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

    @classmethod
    def from_config(cls, scenario: Any) -> PositionSensor:
        """The encoder of ``[sensor]`` on the scenario's true model, seeded with ``simulation.seed``."""
        section, model = scenario.config.sensor, scenario.true_model
        resolution = np.zeros(model.nv)
        prismatic = np.array([kind == "prismatic" for kind in model.dof_kinds])
        if section.counts_per_revolution is not None:
            resolution[~prismatic] = 2 * np.pi / section.counts_per_revolution
        if section.linear_resolution is not None:
            resolution[prismatic] = section.linear_resolution
        return cls(model, section.stuck_start, section.stuck_duration, section.spike_time,
                   scenario.per_joint(section.spike, "sensor.spike"), resolution,
                   scenario.per_joint(section.noise, "sensor.noise"), section.delay, scenario.config.simulation.seed)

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

    @property
    def is_ideal(self) -> bool:
        """Whether every sample is the configuration itself (no quantisation, noise, delay or fault)."""
        return not self._shapes_reading and self.delay == 0 and self.stuck_start is None and self.spike_time is None

    @property
    def has_noise(self) -> bool:
        """Whether any joint's reading is noisy."""
        return bool(np.any(self.noise > 0))

    def write(self, params: Rows, n: int) -> None:
        """The sensor's settings into scenario row n of the packed state's parameters."""
        T, P, I = params.T, params.P, params.I
        T[PF.RESOLUTION, n], T[PF.NOISE, n], T[PF.SPIKE, n] = self.resolution, self.noise, self.spike
        I[KF.SHAPED, n], I[KF.HAS_NOISE, n], I[KF.DELAY, n] = self.shapes_reading, self.has_noise, self.delay
        if self.stuck_start is not None:
            I[KF.HAS_STUCK, n], P[PF.STUCK_START, n] = 1, self.stuck_start
            P[PF.STUCK_END, n] = self.stuck_start + self.stuck_duration
        if self.spike_time is not None:
            I[KF.HAS_SPIKE, n], P[PF.SPIKE_TIME, n] = 1, self.spike_time


class Sampler:
    """The readings of N sensors, one per scenario: sample i of the configurations at t = i · control period.

    Where ``state`` is given, the sensors' fields live in it (the closed loop's own state, which the
    framework's plant shares) and a sample is taken of its plant rows S[Q]; otherwise the sampler has a state
    of its own, with the joint layout of ``model``, and samples the configurations it is handed.

    Args:
        sensors: One sensor per scenario.
        model: The model whose configurations they read.
        control_period: The sampling period [s].
        state: A state to share, or None.
    """

    def __init__(self, sensors: Sequence[PositionSensor], model: RobotModel, control_period: float,
                 state: State | None = None):
        self.sensors, self.size = tuple(sensors), len(sensors)
        self.shared = state is not None
        self.state = state if state is not None else State(self.size, model.nq, model.nv)
        for n, sensor in enumerate(self.sensors):
            if not self.shared:
                write_joints(self.state.params, n, model)
                self.state.params.P[PF.CONTROL_PERIOD, n] = control_period
            sensor.write(self.state.params, n)
        self.ideal = all(sensor.is_ideal for sensor in self.sensors)
        self.noisy = any(sensor.has_noise for sensor in self.sensors)
        self.readings = np.zeros((self.size, max(sensor.delay for sensor in self.sensors) + 1, model.nq))
        self.noise = np.zeros((self.size, NOISE_BLOCK if self.noisy else 1, model.nv))
        self.reset()

    def reset(self) -> None:
        """Restart the noise streams (each sensor's own seed), the delay lines and the faults."""
        self.state.clear("sensor", *(() if self.shared else ("tick",)))
        self._streams = [np.random.default_rng(sensor.seed) for sensor in self.sensors]
        self.samples = 0

    def draw_noise(self) -> None:
        """The next block of each noisy sensor's standard-normal draws (NumPy's generator gives the same stream
        in one call or many)."""
        for n, sensor in enumerate(self.sensors):
            if sensor.has_noise:
                self.noise[n] = self._streams[n].standard_normal((NOISE_BLOCK, sensor.model.nv))

    def read(self, positions: np.ndarray | None = None) -> np.ndarray:
        """The next sample of every scenario (N, nq), a view of S[SAMPLE] (valid until the next read):
        of ``positions`` (N, nq), or of the shared state's S[Q] if None."""
        S = self.state.S
        if positions is not None:
            S[SF.Q] = positions
        i = self.samples
        if self.ideal:
            S[SF.SAMPLE] = S[SF.Q]
        else:
            row = i % NOISE_BLOCK
            if row == 0 and self.noisy:
                self.draw_noise()
            sensor_kernels.sample(*self.state.arrays, self.readings, self.noise, i, row)
        self.samples = i + 1
        return S[SF.SAMPLE]

    def stop(self, n: int) -> None:
        """Take no more samples of scenario n (its plant diverged)."""
        self.state.I[GF.STOPPED, n] = 1

    @property
    def faulty_samples(self) -> np.ndarray:
        """Per scenario, how many samples were stuck or spiked since the reset."""
        return self.state.I[GF.FAULTY].copy()
