"""Base class of the joint velocity observers.

An observer sees only the measured configuration y and the torque applied
over the last control period. The built-in observers are parameter classes:
each states its equations, validates its gains and writes them into the
packed state (``write``), and its kernel (framework/kernels/observers.py)
does the arithmetic, for one scenario or a batch.

A user's own observer is a subclass that implements the Python protocol
instead, and runs on the loop's generic Python slot (one scenario at a time):

* ``reset(position, velocity)`` sets its state and returns the first estimate;
* ``update(measured_position, torque, dt)`` is called once per control tick,
  after the plant has moved for ``dt`` [s] under ``torque`` and a new sample
  ``measured_position`` has been taken; it returns the estimate at that tick.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..layout import State


class Estimate(NamedTuple):
    """What an observer knows at one tick."""

    position: np.ndarray  # estimated configuration (size nq)
    velocity: np.ndarray  # estimated joint velocity q̇ [rad/s or m/s] (size nv)
    uncertainty: np.ndarray  # estimated lumped uncertainty φ [rad/s²] (zeros if none)


class Observer:
    """Estimates joint velocities from joint positions."""

    #: Whether ``Estimate.uncertainty`` carries a real estimate of φ.
    estimates_uncertainty = False
    #: Internal steps per sample interval.
    substeps = 1

    def write(self, state: State, n: int, control_period: float) -> None:
        """Write the observer's parameters into scenario row n of the packed state (built-in observers)."""
        raise NotImplementedError(f"{type(self).__name__} has neither a kernel nor a Python update")

    def reset(self, position: np.ndarray, velocity: np.ndarray) -> Estimate:
        """Start from a configuration and a velocity guess; return the estimate (Python observers)."""
        raise NotImplementedError(f"{type(self).__name__} runs on its kernel; it has no Python reset")

    def update(self, measured_position: np.ndarray, torque: np.ndarray, dt: float) -> Estimate:
        """Advance by ``dt`` [s] given the new sample and the torque held over it (Python observers)."""
        raise NotImplementedError(f"{type(self).__name__} runs on its kernel; it has no Python update")
