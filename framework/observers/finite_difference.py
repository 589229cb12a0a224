"""Baseline: backward finite difference of the positions, then a first-order low-pass."""

from __future__ import annotations

import math

import numpy as np

from ..model import RobotModel
from .observer import Estimate, Observer


class FiniteDifferenceObserver(Observer):
    """v_raw = (y_k ⊖ y_{k−1}) / dt, filtered by v̂ ← v̂ + α (v_raw − v̂).

    α = dt / (T + dt) with T = 1 / (2π f_c): the backward-Euler discretisation
    of a first-order low-pass of cut-off f_c.

    Args:
        model: Robot model (for ⊖ on the configuration manifold).
        cutoff_frequency: Low-pass cut-off f_c [Hz]; ``math.inf`` disables the filter.
    """

    def __init__(self, model: RobotModel, cutoff_frequency: float):
        self.model = model
        self.time_constant = 0.0 if math.isinf(cutoff_frequency) else 1.0 / (2.0 * math.pi * cutoff_frequency)
        self.reset(model.neutral(), np.zeros(model.nv))

    def reset(self, position: np.ndarray, velocity: np.ndarray) -> Estimate:
        self.position = np.array(position, dtype=float)
        self.velocity = np.array(velocity, dtype=float)
        self._zero = np.zeros(self.model.nv)
        return Estimate(self.position, self.velocity, self._zero)

    def update(self, measured_position: np.ndarray, torque: np.ndarray, dt: float) -> Estimate:
        raw = self.model.difference(self.position, measured_position) / dt
        alpha = dt / (self.time_constant + dt)
        self.velocity = self.velocity + alpha * (raw - self.velocity)
        self.position = np.array(measured_position, dtype=float)
        return Estimate(self.position, self.velocity, self._zero)
