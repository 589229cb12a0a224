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

from typing import Any, NamedTuple

import numpy as np

from ..layout import Rows


class Estimate(NamedTuple):
    """What an observer knows at one tick."""

    position: np.ndarray  # estimated configuration (size nq)
    velocity: np.ndarray  # estimated joint velocity q̇ [rad/s or m/s] (size nv)
    uncertainty: np.ndarray  # estimated lumped uncertainty φ [rad/s²] (zeros if none)


class Observer:
    """Estimates joint velocities from joint positions.

    Each observer says what it is, and the loop wires it by these properties alone:
    """

    #: What configs and the command line call it, and what it is in a line (framework/registry.py sets both for
    #: the registered observers).
    name = ""
    summary = "a user's observer"
    #: Whether ``Estimate.uncertainty`` carries a real estimate of φ.
    estimates_uncertainty = False
    #: Whether each internal step calls the controller's model (one ABA): the model-based observers.
    uses_model = False
    #: Steps between two samples, on the sample y_k and the torque τ_k held, before the next sample (the
    #: sliding-mode observers); 0 for an observer that only takes in each new sample.
    internal_steps = 0
    #: Whether it reads the simulated plant's own state (reference runs only: no real plant has that output).
    reads_true_state = False

    @classmethod
    def from_config(cls, scenario: Any) -> Observer:
        """The observer a scenario's config describes (framework/scenario.py: its models, reference and config)."""
        raise NotImplementedError(f"{cls.__name__} is built with its constructor, not from a config")

    def write(self, params: Rows, n: int, control_period: float) -> None:
        """Write the observer's parameters into scenario row n of the parameters (built-in observers)."""
        raise NotImplementedError(f"{type(self).__name__} has neither a kernel nor a Python update")

    def reset(self, position: np.ndarray, velocity: np.ndarray) -> Estimate:
        """Start from a configuration and a velocity guess; return the estimate (Python observers)."""
        raise NotImplementedError(f"{type(self).__name__} runs on its kernel; it has no Python reset")

    def update(self, measured_position: np.ndarray, torque: np.ndarray, dt: float) -> Estimate:
        """Advance by ``dt`` [s] given the new sample and the torque held over it (Python observers)."""
        raise NotImplementedError(f"{type(self).__name__} runs on its kernel; it has no Python update")
