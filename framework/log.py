"""The record of a run: its time series, one row per control tick, and what happened."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import DIVERGENCE_BOUND, SimulationDiverged


@dataclass
class SimulationLog:
    """Time series of one run, one row per control tick."""

    time: np.ndarray  # [s] (T,)
    position: np.ndarray  # true q (T, nq)
    velocity: np.ndarray  # true q̇ [rad/s] (T, nv)
    reference_position: np.ndarray  # q_d (T, nq)
    reference_velocity: np.ndarray  # q̇_d [rad/s] (T, nv)
    measured_position: np.ndarray  # y (T, nq)
    velocity_estimate: np.ndarray  # q̇̂ [rad/s] (T, nv)
    uncertainty_estimate: np.ndarray  # ẑ [rad/s²] (T, nv)
    torque: np.ndarray  # τ [N·m] (T, nv)
    tracking_error: np.ndarray  # q_d ⊖ q [rad] (T, nv)
    joint_names: tuple[str, ...] = ()
    diverged: SimulationDiverged | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    #: An adaptive controller's parameter estimates (T, p), their names in ``meta["parameter_names"]``; or None.
    parameter_estimate: np.ndarray | None = None
    #: The times of ``parameter_estimate``'s rows [s] where they are not every tick's (a kernel controller's
    #: estimates, kept every few ticks and at the end); None: every tick's, ``time``.
    parameter_estimate_time: np.ndarray | None = None

    @staticmethod
    def array_names() -> tuple[str, ...]:
        """Names of the time-series fields."""
        return ("time", "position", "velocity", "reference_position", "reference_velocity",
                "measured_position", "velocity_estimate", "uncertainty_estimate", "torque",
                "tracking_error")

    @property
    def velocity_error(self) -> np.ndarray:
        """Velocity-estimation error q̇ − q̇̂ [rad/s] (T, nv)."""
        return self.velocity - self.velocity_estimate

    def save_npz(self, path: str | Path) -> None:
        """Write every time series, the joint names and the divergence status (uncompressed: zlib shrinks
        these float series by only about a third); an adaptive controller's estimates as ``parameter_estimate``
        with ``parameter_names``."""
        arrays = {name: getattr(self, name) for name in self.array_names()}
        if self.parameter_estimate is not None:
            arrays["parameter_estimate"] = self.parameter_estimate
            arrays["parameter_names"] = np.array(self.meta.get("parameter_names", []))
            arrays["parameter_estimate_time"] = self.time if self.parameter_estimate_time is None \
                else self.parameter_estimate_time
        np.savez(
            path,
            **arrays,
            joint_names=np.array(self.joint_names),
            diverged=np.array(self.diverged is not None),
            diverged_message=np.array(str(self.diverged) if self.diverged else ""),
        )


def check_finite(time: float, position: np.ndarray, velocity: np.ndarray, dof_names: tuple[str, ...],
                 q_names: tuple[str, ...]) -> None:
    """Raise SimulationDiverged naming the joint if the state is not finite or too large."""
    for quantity, values, names in (("velocity", velocity, dof_names), ("position", position, q_names)):
        bad = ~(np.abs(values) < DIVERGENCE_BOUND)  # also true for NaN
        if bad.any():
            i = int(np.argmax(bad))
            raise SimulationDiverged(time, names[i], quantity, float(values[i]))
