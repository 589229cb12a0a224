"""Baseline: backward finite difference of the positions, then a first-order low-pass.

    v_raw = (y_k ⊖ y_{k−1}) / dt,   v̂ ← v̂ + α (v_raw − v̂),   α = dt / (T + dt)

with T = 1 / (2π f_c): the backward-Euler discretisation of a first-order
low-pass of cut-off f_c. Kernel: ``sampled_step`` in framework/kernels/observers.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..config import positive
from ..exceptions import ConfigError
from ..kernels.observers import FINITE_DIFFERENCE
from ..layout import KF, PF, Rows
from ..model import RobotModel
from ..registry import OBSERVERS
from .observer import Observer


@dataclass(frozen=True)
class FiniteDifferenceSection:
    """Finite-difference baseline."""

    cutoff_frequency: float = field(default=50.0, metadata=positive(allow_inf=True))  # low-pass f_c [Hz]; inf: none


@OBSERVERS.register("fd", "finite difference plus a low-pass", section=FiniteDifferenceSection,
                    key="finite_difference")
class FiniteDifferenceObserver(Observer):
    """Filtered backward difference of the measured positions.

    Args:
        model: Robot model (for ⊖ on the configuration manifold).
        cutoff_frequency: Low-pass cut-off f_c [Hz]; ``math.inf`` disables the filter.
    """

    def __init__(self, model: RobotModel, cutoff_frequency: float):
        if not cutoff_frequency > 0:
            raise ConfigError(f"the cut-off frequency must be > 0 Hz, got {cutoff_frequency}")
        self.model = model
        self.time_constant = 0.0 if math.isinf(cutoff_frequency) else 1.0 / (2.0 * math.pi * cutoff_frequency)

    def write(self, params: Rows, n: int, control_period: float) -> None:
        params.I[KF.OBSERVER, n] = FINITE_DIFFERENCE
        params.P[PF.FD_ALPHA, n] = control_period / (self.time_constant + control_period)

    @classmethod
    def from_config(cls, scenario: Any) -> FiniteDifferenceObserver:
        """The filter of ``[observers.finite_difference]`` on the scenario's nominal model."""
        return cls(scenario.nominal_model, scenario.config.observers.finite_difference.cutoff_frequency)
