"""What every plant backend offers the closed loop: N robots stepped with a held torque.

The simulation (framework/simulation.py) runs one loop, whatever the
backend: per tick, the sensor reads the backend's configurations, the
controller side (a ControlLoop) turns the readings into torques, and the
backend holds them for one control period. A backend for another simulator
(Drake, PyBullet) or a driver of the arm itself implements this interface
and is listed in ``framework.plants.PLANTS``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..exceptions import SimulationDiverged


class PlantBackend(ABC):
    """N robots of one joint layout that a closed loop drives, one control period at a time.

    Arrays have one row per scenario, in the controller's joint order and configuration layout: (N, nq)
    configurations, (N, nv) velocities and torques.

    Attributes:
        size: The number of scenarios N.
        joint_names: The degrees of freedom, in the controller's order.
        control_period: The length of one :meth:`step` [s].
        notes: What the backend did that a user should know (ignored actuators, a repaired inertia ...).
    """

    #: What configs and the command line call it, and what it is in a line (framework/registry.py sets both).
    name: str
    summary: str
    size: int
    joint_names: tuple[str, ...]
    control_period: float
    notes: list[str]

    @abstractmethod
    def reset(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        """Set every scenario's state at t = 0: (N, nq) configurations and (N, nv) velocities."""

    @abstractmethod
    def step(self, torques: np.ndarray) -> int:
        """Apply ``torques`` (N, nv) [N·m or N] for one control period; the number of live scenarios whose
        state left the divergence bound (or turned NaN) during it, or that failed otherwise (:meth:`failure`),
        0 if none."""

    @abstractmethod
    def positions(self) -> np.ndarray:
        """The true configurations now (N, nq) (a view the next step may change)."""

    @abstractmethod
    def velocities(self) -> np.ndarray:
        """The true velocities now (N, nv) [rad/s or m/s] (a view the next step may change)."""

    def failure(self, n: int) -> SimulationDiverged | None:
        """Why scenario n failed in the last step, where the backend knows more than its state shows (MuJoCo
        resets a state it could not integrate: the state is then finite, the run is not); None otherwise."""
        return None

    @abstractmethod
    def stop(self, n: int) -> None:
        """Leave scenario n alone from now on (it diverged)."""

    @property
    @abstractmethod
    def time(self) -> float:
        """Time since reset [s]."""

    def close(self) -> None:  # noqa: B027 - an optional hook: most backends hold nothing
        """Release what the backend holds (a viewer, a file)."""
