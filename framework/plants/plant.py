"""What every plant backend offers a control loop."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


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

    def close(self) -> None:
        """Release what the backend holds (a viewer, a file)."""
