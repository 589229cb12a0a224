"""Base class of the joint velocity observers.

An observer sees only the measured configuration y and the torque applied
over the last control period. Its protocol, used by the simulation loop:

* ``reset(position, velocity)`` sets its state and returns the first estimate;
* ``update(measured_position, torque, dt)`` is called once per control tick,
  after the plant has moved for ``dt`` [s] under ``torque`` and a new sample
  ``measured_position`` has been taken; it returns the estimate at that tick.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np


class Estimate(NamedTuple):
    """What an observer knows at one tick."""

    position: np.ndarray  # estimated configuration (size nq)
    velocity: np.ndarray  # estimated joint velocity q̇ [rad/s or m/s] (size nv)
    uncertainty: np.ndarray  # estimated lumped uncertainty φ [rad/s²] (zeros if none)


class Observer(ABC):
    """Estimates joint velocities from joint positions."""

    #: Whether ``Estimate.uncertainty`` carries a real estimate of φ.
    estimates_uncertainty = False

    @abstractmethod
    def reset(self, position: np.ndarray, velocity: np.ndarray) -> Estimate:
        """Start from a configuration and a velocity guess; return the estimate."""

    @abstractmethod
    def update(self, measured_position: np.ndarray, torque: np.ndarray, dt: float) -> Estimate:
        """Advance by ``dt`` [s] given the new sample and the torque held over it."""
