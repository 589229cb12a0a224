"""What every plant backend offers a control loop."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..engine import NOISE_BLOCK, write_joints
from ..kernels import sensor as sensor_kernels
from ..layout import GF, SF, State
from ..model import RobotModel
from ..sensor import PositionSensor


class PlantBackend(ABC):
    """A robot that a control loop drives, one control period at a time.

    Attributes:
        joint_names: The degrees of freedom, in the controller's order.
        control_period: The length of one :meth:`step` [s].
    """

    joint_names: tuple[str, ...]
    control_period: float

    @abstractmethod
    def reset(self, position: np.ndarray, velocity: np.ndarray) -> None:
        """Set the state at t = 0: the configuration (the controller's layout, nq) and the velocity (nv)."""

    @abstractmethod
    def step(self, torque: np.ndarray) -> None:
        """Apply ``torque`` (nv, the controller's order) [N·m or N] for one control period."""

    @abstractmethod
    def measure(self) -> np.ndarray:
        """The sensor's reading of the configuration now (the controller's layout, nq)."""

    @property
    @abstractmethod
    def position(self) -> np.ndarray:
        """The true configuration now (nq)."""

    @property
    @abstractmethod
    def velocity(self) -> np.ndarray:
        """The true velocity now (nv) [rad/s or m/s]."""

    @property
    @abstractmethod
    def time(self) -> float:
        """Time since reset [s]."""

    def close(self) -> None:  # noqa: B027 - an optional hook: most backends hold nothing
        """Release what the backend holds (a viewer, a file)."""


class Sampler:
    """A position sensor's readings of a configuration, by the sensor's kernel (for any plant).

    Args:
        sensor: The sensor: resolution, noise, delay and faults.
        model: The model whose configurations it reads.
    """

    def __init__(self, sensor: PositionSensor, model: RobotModel):
        self.sensor, self.model = sensor, model
        self.state = State(1, model.nq, model.nv)
        self._readings = np.zeros((1, sensor.delay + 1, model.nq))
        self._noise = np.zeros((1, NOISE_BLOCK, model.nv))
        self.reset()

    def reset(self) -> None:
        """Restart the noise stream, the delay line and the faults."""
        state = self.state
        state.S[:], state.G[:] = 0.0, 0
        state.I[GF.ALIVE] = 1
        write_joints(state, 0, self.model)
        self.sensor.reset()
        self.sensor.write(state, 0)
        state.P[SF.CONTROL_PERIOD, 0] = 1.0  # samples are counted, t = i: set per sample below
        self._samples = 0

    def sample(self, position: np.ndarray, control_period: float = 1.0) -> np.ndarray:
        """The next reading of ``position`` (sample i is taken at t = i · control_period)."""
        if self.sensor.is_ideal:
            return np.array(position, dtype=float)
        state = self.state
        state.P[SF.CONTROL_PERIOD, 0] = control_period
        state.C[SF.Q, 0] = position
        i, row = self._samples, self._samples % NOISE_BLOCK
        if row == 0 and self.sensor.has_noise:
            self._noise[0] = self.sensor.noise_draws(NOISE_BLOCK)
        sensor_kernels.sample(*state.arrays, self._readings, self._noise, i, row)
        self._samples += 1
        return state.C[SF.SAMPLE, 0].copy()
