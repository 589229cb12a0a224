"""Base class of the joint-space tracking controllers.

The built-in controllers are parameter classes: each states its law,
validates its gains and writes them into the packed state (``write``); its
arithmetic is in framework/kernels/controllers.py, around one RNEA call.

A user's own controller is a subclass that implements the Python protocol
instead, and runs on the loop's generic Python slot (one scenario at a
time): ``reset()`` before a run, then once per control tick
``step(measured_position, estimate, reference, dt)`` returns the torque to
hold until the next tick. Controllers see the measured configuration and
the observer's estimate, never the plant's true velocity.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ..layout import Rows, State
from ..observers.observer import Estimate


class ReferencePoint(NamedTuple):
    """The desired motion at one tick."""

    position: np.ndarray  # q_d, a configuration (size nq)
    velocity: np.ndarray  # q̇_d [rad/s or m/s] (size nv)
    acceleration: np.ndarray  # q̈_d [rad/s² or m/s²] (size nv)


class ParameterEstimates(NamedTuple):
    """What an adaptive controller estimated on line (``Controller.estimates``)."""

    names: tuple[str, ...]  # each parameter's name
    values: np.ndarray  # the estimate at each tick (T, p)
    summary: dict[str, Any]  # what a run reports of them (metrics.json)


class Controller:
    """Computes joint torques from measurements, estimates and a reference."""

    #: What configs and the command line call it, and what it is in a line (framework/registry.py sets both for
    #: the registered controllers).
    name = ""
    summary = "a user's controller"
    #: The velocity its kernel's RNEA call takes: the observer's estimate (X2), or REST (zero: RNEA is then the
    #: gravity torque plus M a_ref).
    rnea_velocity = "X2"

    @classmethod
    def from_config(cls, scenario: Any) -> Controller:
        """The controller a scenario's config describes (framework/scenario.py: its models, reference and config)."""
        raise NotImplementedError(f"{cls.__name__} is built with its constructor, not from a config")

    def write(self, params: Rows, n: int, control_period: float) -> None:
        """Write the controller's parameters into scenario row n of the parameters (built-in controllers)."""
        raise NotImplementedError(f"{type(self).__name__} has neither a kernel nor a Python step")

    def estimates(self, state: State | None = None, n: int = 0) -> ParameterEstimates | None:
        """The parameters it estimated on line (None: it estimates none): a Python controller's tick by tick, a
        kernel controller's at the end of scenario n's run, read from the run's ``state``."""
        return None

    def reset(self) -> None:
        """Forget anything learned during a previous run (Python controllers; a built-in one keeps what it
        learns in the run's state)."""

    def step(self, measured_position: np.ndarray, estimate: Estimate, reference: ReferencePoint,
             dt: float) -> np.ndarray:
        """Torque [N·m or N] to apply over the next ``dt`` [s] (Python controllers)."""
        raise NotImplementedError(f"{type(self).__name__} runs on its kernel; it has no Python step")
