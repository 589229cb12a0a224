"""Base class of the joint-space tracking controllers.

Protocol used by the simulation loop: ``reset()`` before a run, then once per
control tick ``step(measured_position, estimate, reference, dt)`` returns the
torque to hold until the next tick. Controllers see the measured
configuration and the observer's estimate, never the plant's true velocity.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from ..observers.observer import Estimate


class ReferencePoint(NamedTuple):
    """The desired motion at one tick."""

    position: np.ndarray  # q_d, a configuration (size nq)
    velocity: np.ndarray  # q̇_d [rad/s or m/s] (size nv)
    acceleration: np.ndarray  # q̈_d [rad/s² or m/s²] (size nv)


class Controller(ABC):
    """Computes joint torques from measurements, estimates and a reference."""

    def reset(self) -> None:
        """Forget anything learned during a previous run."""

    @abstractmethod
    def step(
        self,
        measured_position: np.ndarray,
        estimate: Estimate,
        reference: ReferencePoint,
        dt: float,
    ) -> np.ndarray:
        """Torque [N·m or N] to apply over the next ``dt`` [s]."""
